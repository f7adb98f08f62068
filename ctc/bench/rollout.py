"""The sweep anchor: ``mujoco.rollout`` closed by a native C control callback, against ``ctc.sweep``, per case.

The workload: the paper's arm, one-second runs of the paper's motion from an initial error of
:data:`INITIAL_ERROR` on every joint, continuous computed torque (the exact model) over a grid of
K_p × K_d (2000 cases: 50 × 40; :func:`gain_spec`). The two sides, in this process, one thread each,
in alternating rounds (CPU time, ``time.process_time``; medians of :data:`ROUNDS`):

- ``ctc``: :func:`ctc.sweep` of the spec on one thread (``executor="threads", workers=1``, no folder,
  no figures): building the cases, the kernel batches, the figures of every case;
- ``mujoco``: :class:`mujoco.rollout.Rollout` with ``nthread=0`` (the calling thread) over the same
  cases' initial states, the control callback ``ctc_mj_control`` of :mod:`ctc.bench.mujoco_c` (a C
  function given to ``mujoco.set_mjcb_control`` as a ctypes function pointer: the bindings install the
  pointer itself, no Python runs per stage) computing τ = M y + bias at every RK4 stage, with each
  case's gains as its ``mjSTATE_USERDATA`` control (read by the callback; the bindings' timer callback
  removed first by ``mujoco.mj_resetCallbacks()``). The cases go in chunks of :data:`CHUNK` (the
  rollout writes every step's state: 2000 cases at once would hold ~80 MB of them).

Checks: the rollout's end states equal the tight C loop's run of the same gains (the callback closes
the loop), the RMS tracking error per case equals ``ctc.sweep``'s ``rms_error`` column (the same
2000 problems) to :data:`ctc.bench.suite.MUJOCO_TOL`.
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np

from ctc.bench.mujoco import mjcf_from_model
from ctc.bench.mujoco_c import MujocoC
from ctc.robot import load_robot

__all__ = ["CHUNK", "INITIAL_ERROR", "ROUNDS", "TOL", "MujocoRollout", "gain_spec", "rollout_anchor"]

#: Rounds of the interleaved timing (full size; quick: 2).
ROUNDS = 5
#: Cases per rollout call.
CHUNK = 250
#: The initial error of every case [rad] on every joint (on the trajectory, every gain tracks it exactly).
INITIAL_ERROR = 0.1
#: End states and RMS errors must agree this well [rad, rad/s] (MuJoCo's arithmetic against ctc's).
TOL = 1e-6


def gain_spec(kp_values: int, kd_values: int, duration: float) -> dict[str, Any]:
    """The sweep: K_p in [10, 160] [1/s²] (geometric) × K_d in [2, 26] [1/s], ``duration`` [s] each, continuous."""
    return {
        "simulation": {"duration": duration, "initial_error": INITIAL_ERROR},
        "sweep": {
            "controller.kp": [float(x) for x in np.geomspace(10.0, 160.0, kp_values)],
            "controller.kd": [float(x) for x in np.linspace(2.0, 26.0, kd_values)],
        },
    }


class MujocoRollout:
    """The MuJoCo side of the sweep anchor: the two-link model, one data, the cases, the callback, a one-thread pool.

    Args:
        loops: the compiled C loops (their desired motion is set here: the paper's, ``duration`` s).
        kp: each case's K_p [1/s²] (every joint), shape (cases,).
        kd: each case's K_d [1/s], shape (cases,).
        duration: each case's simulated time [s].
        dt: the RK4 step [s].

    Every case starts at q_des(0) + :data:`INITIAL_ERROR`, v_des(0), t = 0. Call :meth:`close` at the end.
    """

    def __init__(self, loops: MujocoC, kp: np.ndarray, kd: np.ndarray, duration: float, dt: float) -> None:
        import mujoco
        from mujoco import rollout

        from ctc.simulation import default_trajectory

        self.mujoco, self.loops = mujoco, loops
        self.robot = load_robot("two_link")
        self.model = mujoco.MjModel.from_xml_string(mjcf_from_model(self.robot.model, dt))
        self.data = mujoco.MjData(self.model)
        self.n = round(duration / dt)
        s = default_trajectory(self.robot).sample(np.arange(2 * self.n + 1) * (dt / 2))
        self.q_des = s.q[::2]  # (N + 1, nv): the samples of the steps
        loops.set_desired(s.q, s.v, s.a, dt)
        nv = self.robot.nv
        self.q0, self.v0 = s.q[0] + INITIAL_ERROR, s.v[0].copy()  # revolute joints: q ⊕ δ = q + δ
        self.gains = np.column_stack([np.repeat(kp[:, None], nv, 1), np.repeat(kd[:, None], nv, 1)])  # (cases, 2 nv)
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:], self.data.qvel[:] = self.q0, self.v0
        one = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self.data, one, spec)
        self.initial = np.tile(one, (len(kp), 1))  # (cases, nstate): t = 0, q0, v0
        self.nq = self.model.nq
        self.pool = rollout.Rollout(nthread=0)
        self.callback = loops.control_callback()  # kept alive while installed

    def run(self) -> tuple[np.ndarray, np.ndarray]:
        """Every case; the final states (cases, nq + nv) and the RMS error per case and joint (cases, nv) [rad]."""
        mujoco = self.mujoco
        mujoco.mj_resetCallbacks()
        mujoco.set_mjcb_control(self.callback)
        ends, rms = [], []
        try:
            for start in range(0, len(self.initial), CHUNK):
                part = slice(start, start + CHUNK)
                state, _ = self.pool.rollout(
                    self.model, self.data, self.initial[part], self.gains[part][:, None, :],
                    control_spec=mujoco.mjtState.mjSTATE_USERDATA.value, nstep=self.n,
                )  # fmt: skip
                q = state[:, :, 1 : 1 + self.nq]  # (chunk, N, nq): steps 1..N (column 0 is the time)
                e = np.concatenate([np.broadcast_to(self.q_des[0] - self.q0, (len(q), 1, self.nq)),
                                    self.q_des[None, 1:] - q], axis=1)  # fmt: skip
                rms.append(np.sqrt(np.mean(e**2, axis=1)))
                ends.append(state[:, -1, 1:].copy())
        finally:
            mujoco.set_mjcb_control(None)
        return np.concatenate(ends), np.concatenate(rms)

    def tight_end(self, case: int) -> np.ndarray:
        """The tight C loop's final (q, v) for one case's gains (continuous control), shape (nq + nv,)."""
        nv = self.robot.nv
        self.loops.run(self.model, self.data, self.q0, self.v0, self.gains[case, :nv], self.gains[case, nv:], self.n,
                       continuous=True, tight=True)  # fmt: skip
        return np.concatenate([self.data.qpos, self.data.qvel])

    def close(self) -> None:
        """Shut the rollout's pool down."""
        self.pool.close()


def _cpu(fn: Any) -> tuple[float, Any]:
    start = time.process_time()
    out = fn()
    return time.process_time() - start, out


def rollout_anchor(loops: MujocoC, quick: bool = False, progress: Any = None) -> dict[str, Any]:
    """``ctc.sweep`` per case ÷ ``mujoco.rollout`` per case on the same gain cases (see the module docstring).

    Args:
        loops: the compiled C loops (:class:`ctc.bench.mujoco_c.MujocoC`).
        quick: 4 × 5 cases of 0.05 s, 2 rounds (the same keys).
        progress: called with a short text before each part.

    Returns:
        dict with cases, case_duration_s, rounds, ctc_cpu_ms_per_case, mujoco_cpu_ms_per_case (medians),
        per_case_vs_mujoco_rollout (their ratio), the rounds' figures, check (the rollout against the
        tight C loop and against the sweep's RMS errors), clock, what.
    """
    from ctc.sweeps import sweep
    from ctc.sweeps.cases import CaseSet
    from ctc.sweeps.spec import as_spec

    say = progress or (lambda text: None)
    kp_n, kd_n, duration, rounds = (4, 5, 0.05, 2) if quick else (50, 40, 1.0, ROUNDS)
    spec = as_spec(gain_spec(kp_n, kd_n, duration))
    sweep(as_spec(gain_spec(2, 2, duration)), executor="threads", workers=1, figures=False)  # warm-up: imports, model
    cases = list(CaseSet(spec))  # by index
    kp, kd = (np.array([c.values[key] for c in cases], dtype=float) for key in ("controller.kp", "controller.kd"))
    side = MujocoRollout(loops, kp, kd, duration, spec.base.simulation.dt)
    try:
        say(f"sweep anchor: {len(kp)} cases, ctc.sweep (1 thread) and mujoco.rollout (1 thread), {rounds} rounds")
        times: dict[str, list[float]] = {"ctc": [], "mujoco": []}
        for _ in range(rounds):  # alternating: a drift of the shared machine hits both
            spent, result = _cpu(lambda: sweep(spec, executor="threads", workers=1, figures=False))
            times["ctc"].append(spent)
            spent, (ends, rms) = _cpu(side.run)
            times["mujoco"].append(spent)
        tight = np.array([side.tight_end(i) for i in (0, len(kp) - 1)])
    finally:
        side.close()
    table = result.table.to_pydict()
    n = len(kp)
    ours, theirs = (1e3 * statistics.median(times[k]) / n for k in ("ctc", "mujoco"))
    ctc_rms = np.empty_like(rms)
    ctc_rms[np.array(table["index"])] = np.array(table["rms_error"], dtype=float)  # rows by case index
    rms_diff = float(np.max(np.abs(rms - ctc_rms)))
    tight_diff = float(np.max(np.abs(ends[[0, n - 1]] - tight)))
    return {
        "cases": n,
        "case_duration_s": duration,
        "rounds": rounds,
        "ctc_cpu_ms_per_case": ours,
        "mujoco_cpu_ms_per_case": theirs,
        "per_case_vs_mujoco_rollout": ours / theirs,
        "ctc_cpu_s_rounds": times["ctc"],
        "mujoco_cpu_s_rounds": times["mujoco"],
        "check": {
            "max_abs_end_diff_vs_tight_c_loop": tight_diff,
            "max_abs_rms_error_diff_vs_sweep_rad": rms_diff,
            "tolerance": TOL,
            "passed": tight_diff <= TOL and rms_diff <= TOL,
        },
        "clock": "time.process_time (CPU time of every thread of this process; both sides run on this thread)",
        "what": "ctc.sweep(spec, executor='threads', workers=1, figures=False) against mujoco.rollout.Rollout("
        "nthread=0) with the native control callback ctc_mj_control (tau = M y + bias at every RK4 stage, "
        "gains as mjSTATE_USERDATA controls); continuous control, 1 ms RK4, the same K_p x K_d cases",
    }
