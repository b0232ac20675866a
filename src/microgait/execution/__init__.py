"""Execution: the MuJoCo world (robot + course), the trial loop and the stability monitor."""
