"""Locomotion planning: stride goals (high level), base/swing trajectories and interlimb
coordination (mid level), and plan modification."""
