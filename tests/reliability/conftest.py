"""Reliability tests: print how many fuzzed inputs, kill points and divergence cases ran."""

from __future__ import annotations

from reliability_support import FIGURES


def pytest_terminal_summary(terminalreporter) -> None:
    if not FIGURES:
        return
    terminalreporter.section("reliability figures")
    for name, count in sorted(FIGURES.items()):
        terminalreporter.write_line(f"{name:<40} {count:>6}")
