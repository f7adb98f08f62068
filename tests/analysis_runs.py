"""Regulation runs for the loop analysis tests (tests/analysis): a constant desired motion, a small initial error."""

from __future__ import annotations

import numpy as np

Q_STAR = (0.3, 0.5)  # the regulated configuration [rad], inside every test robot's limits


def regulation_toml(
    robot: str,
    kp: float,
    kd: float,
    period: float,
    delay: int = 0,
    lag: float = 0.0,
    filter_hz: float | None = None,
    duration: float = 1.0,
    error: float = 1e-4,
) -> str:
    """A run config: hold Q_STAR, start ``error`` off it, sampled with these settings."""
    sensor = "" if filter_hz is None else f'[sensor]\nvelocity = "difference"\nvelocity_filter_hz = {filter_hz}\n'
    plant = "" if lag == 0 else f"[plant]\nactuator_time_constant = {lag}\n"
    return (
        f'[robot]\nsource = "{robot}"\n[controller]\nkp = {kp!r}\nkd = {kd!r}\ndelay_periods = {delay}\n'
        f'[trajectory]\nkind = "quintic"\nq_start = {list(Q_STAR)}\nq_end = {list(Q_STAR)}\nduration = 1.0\n'
        f"{plant}{sensor}[simulation]\nduration = {duration!r}\ncontrol_period = {period!r}\n"
        f'initial_error = {error!r}\nengine = "kernel"\n'
    )  # fmt: skip


def at_instants(e: np.ndarray, period: float, dt: float = 1e-3) -> np.ndarray:
    """The rows of the control instants."""
    return e[:: round(period / dt)]


def ar_rate(e: np.ndarray, skip: int, order: int = 3) -> float:
    """The decay (growth) rate per period of a sampled error, measured: the largest root of its least-squares AR fit."""
    x = e[skip:] / np.max(np.abs(e[skip:]))
    rows = np.array([x[i : i + order][::-1] for i in range(len(x) - order)])
    c, *_ = np.linalg.lstsq(rows, x[order:], rcond=None)
    return float(np.max(np.abs(np.roots(np.concatenate([[1.0], -c])))))
