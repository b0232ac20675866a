"""``python -m microgait.cli``."""

from microgait.cli import main

main()
