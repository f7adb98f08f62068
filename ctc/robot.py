"""Robots: a URDF file, the paper's two-link arm, or an example-robot-data name.

:func:`load_robot` is the one entry point. It returns a :class:`Robot`, a small
object of ours that holds the Pinocchio model (gravity set explicitly and
recorded) and what the controller, the simulator and the viewer need to know
about it. We never attach attributes to a ``pin.Model``.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ctc.exceptions import CtcError, InvalidConfig, RobotFileError, RobotNotFound
from ctc.joints import entry_names
from ctc.two_link.params import PAPER_GRAVITY
from ctc.urdf.meshes import mesh_package_dirs

#: Gravity magnitude for any robot but the paper's arm [m/s²] (Pinocchio's default).
DEFAULT_GRAVITY = 9.81

#: The name of the paper's arm; it loads ``robots/two_link.urdf`` with |g| = 9.8.
TWO_LINK = "two_link"

_REPO_ROBOTS = Path(__file__).resolve().parent.parent / "robots"
_PACKAGED_ROBOTS = Path(__file__).resolve().parent / "robots"  # installed by CMakeLists.txt
_FLOATING_JOINTS = ("JointModelFreeFlyer", "JointModelPlanar", "JointModelSpherical")


@dataclass(frozen=True)
class RobotSpec:
    """The ``[robot]`` section of a run spec: which robot, and how it is loaded (see :func:`load_robot`).

    Attributes:
        source: a URDF path, "two_link" (the paper's arm) or an example-robot-data name.
        gravity: |g| [m/s²] along −z, or a 3-vector [m/s²] (None: 9.8 for "two_link", else 9.81).
        lock: joints locked at their reference value (the Panda's fingers).
        package_dirs: folders searched first for ``package://`` mesh paths.
        balance_inertia: nudge principal moments that miss the triangle inequality by <= 1 % (CAD round-off).
        mimic: build ``<mimic>`` joints as Pinocchio mimic joints (False: as independent joints).
    """

    source: str = field(default="two_link", metadata={"what": "a URDF path or robot name"})
    gravity: float | tuple[float, ...] | None = field(default=None, metadata={"what": "a number [m/s^2]"})
    lock: tuple[str, ...] = field(default=(), metadata={"what": "a list of joint names"})
    package_dirs: tuple[str, ...] = field(default=(), metadata={"what": "a list of folders"})
    balance_inertia: bool = False
    mimic: bool = True

    def load(self) -> Robot:
        """The robot (:func:`load_robot` with these settings)."""
        return load_robot(
            self.source, gravity=self.gravity, lock=self.lock, package_dirs=self.package_dirs,
            balance_inertia=self.balance_inertia, mimic=self.mimic,
        )  # fmt: skip


def two_link_urdf_path() -> Path:
    """Path of ``robots/two_link.urdf`` (generated from Table 1): the repository's, else the installed copy."""
    repo = _REPO_ROBOTS / "two_link.urdf"
    return repo if repo.is_file() else _PACKAGED_ROBOTS / "two_link.urdf"


@dataclass(frozen=True, eq=False, init=False)
class Robot:
    """A fixed-base manipulator loaded into Pinocchio.

    Attributes:
        model: the Pinocchio model; its gravity is set by the loader.
        name: a short name ("two_link", "panda", or the URDF's robot name).
        source: what was loaded: the URDF file's absolute path, ``"two_link"`` or the
            example-robot-data name.
        urdf_path: the URDF file behind the model, for loading visuals.
        package_dirs: folders searched for ``package://`` mesh paths.
        q_ref: reference configuration [rad or m], shape (nq,).
        locked_joints: names of joints locked at their reference value (with the mimic
            joints of those locked, which Pinocchio has to lock too).
        tool_frame: name of an end-effector frame, if one is known.
        unlocked: the model and its reference configuration before locking joints
            (``None`` when nothing is locked); :meth:`geometry_model` reduces the
            URDF's geometry with it.
        warnings: what the URDF check found but let pass (e.g. a mesh file not found).
        spec: how it was loaded (:func:`load_robot`'s settings, resolved: the source and package folders as
            absolute paths, the gravity's magnitude), None for a robot built by hand; a run spec's ``[robot]``.

    The constructor takes the attributes in this order; all but the first three are optional,
    and ``q_ref=None`` (the default) stands for Pinocchio's neutral configuration.
    """

    model: pin.Model
    name: str
    source: str
    urdf_path: Path | None
    package_dirs: tuple[str, ...]
    q_ref: np.ndarray
    locked_joints: tuple[str, ...]
    tool_frame: str | None
    unlocked: tuple[pin.Model, np.ndarray] | None = field(repr=False)
    warnings: tuple[str, ...]
    spec: RobotSpec | None

    def __init__(
        self,
        model: pin.Model,
        name: str,
        source: str,
        urdf_path: Path | None = None,
        package_dirs: tuple[str, ...] = (),
        q_ref: np.ndarray | None = None,
        locked_joints: tuple[str, ...] = (),
        tool_frame: str | None = None,
        unlocked: tuple[pin.Model, np.ndarray] | None = None,
        warnings: tuple[str, ...] = (),
        spec: RobotSpec | None = None,
    ) -> None:
        attributes = {
            "model": model,
            "name": name,
            "source": source,
            "urdf_path": urdf_path,
            "package_dirs": package_dirs,
            "q_ref": pin.neutral(model) if q_ref is None else q_ref,
            "locked_joints": locked_joints,
            "tool_frame": tool_frame,
            "unlocked": unlocked,
            "warnings": warnings,
            "spec": spec,
        }
        for key, value in attributes.items():
            object.__setattr__(self, key, value)

    def copy(self) -> Robot:
        """The robot on its own copy of the Pinocchio model (a controller's, apart from the plant's)."""
        return dataclasses.replace(self, model=self.model.copy())

    @property
    def nq(self) -> int:
        """Size of the configuration vector q."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Size of the velocity vector v (number of degrees of freedom)."""
        return self.model.nv

    @property
    def gravity(self) -> np.ndarray:
        """Gravity acceleration vector of the model [m/s²], shape (3,)."""
        return np.array(self.model.gravity.linear, dtype=float)

    @property
    def gravity_magnitude(self) -> float:
        """|g| [m/s²]."""
        return float(np.linalg.norm(self.gravity))

    @property
    def joint_names(self) -> list[str]:
        """Names of the movable joints, in model order (universe excluded), mimic joints included."""
        return list(self.model.names)[1:]

    @property
    def mimic_joints(self) -> dict[str, str]:
        """Mimic joint -> the joint it follows (no DoF and no configuration entry of its own)."""
        pairs = zip(self.model.mimicking_joints, self.model.mimicked_joints, strict=True)
        return {self.model.names[m]: self.model.names[p] for m, p in pairs}

    @property
    def dof_names(self) -> list[str]:
        """One name per degree of freedom (velocity index), length nv."""
        return entry_names(self.model, "v")

    @property
    def config_names(self) -> list[str]:
        """One name per configuration entry, length nq (a continuous joint's cos, sin: ``name[0]``, ``name[1]``)."""
        return entry_names(self.model, "q")

    @property
    def is_paper_arm(self) -> bool:
        """True for the two-link arm of Table 1 loaded by name."""
        return self.source == TWO_LINK

    @property
    def has_continuous_joints(self) -> bool:
        """True when the configuration space differs from the velocity space (nq ≠ nv)."""
        return self.nq != self.nv

    def is_prismatic(self, dof: int) -> bool:
        """True when degree of freedom ``dof`` (a velocity index) is a prismatic joint's (m, m/s, N)."""
        for jid in range(1, self.model.njoints):
            j = self.model.joints[jid]
            if j.idx_v <= dof < j.idx_v + j.nv:
                return j.shortname().startswith("JointModelP") and not j.shortname().startswith("JointModelPlanar")
        return False

    def dof_units(self, quantity: str) -> list[str]:
        """The unit of each degree of freedom, length nv, for a quantity.

        Args:
            quantity: "position" (rad | m, also of an error e), "velocity", "acceleration" or "effort" (N m | N).
        """
        table = {
            "position": ("rad", "m"),
            "velocity": ("rad/s", "m/s"),
            "acceleration": ("rad/s^2", "m/s^2"),
            "effort": ("N m", "N"),
        }
        revolute, prismatic = table[quantity]
        return [prismatic if self.is_prismatic(i) else revolute for i in range(self.nv)]

    def config_units(self) -> list[str]:
        """The unit of each configuration entry, length nq: rad, m, or "" for a continuous joint's cos and sin."""
        units = [""] * self.nq
        for jid in range(1, self.model.njoints):
            j = self.model.joints[jid]
            if j.nq == 2 and j.nv == 1:
                continue  # (cos θ, sin θ): unitless
            for k in range(j.nq):
                units[j.idx_q + k] = "m" if self.is_prismatic(j.idx_v + min(k, j.nv - 1)) else "rad"
        return units

    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper joint position limits, shapes (nq,), (nq,); ±inf where none.

        Continuous joints (cos/sin pairs) and URDF limits with lower ≥ upper count as
        unlimited.
        """
        lower = np.array(self.model.lowerPositionLimit, dtype=float)
        upper = np.array(self.model.upperPositionLimit, dtype=float)
        bad = ~(np.isfinite(lower) & np.isfinite(upper) & (upper > lower))
        for jid in range(1, self.model.njoints):
            j = self.model.joints[jid]
            if j.nq != j.nv:
                bad[j.idx_q : j.idx_q + j.nq] = True
        lower[bad] = -np.inf
        upper[bad] = np.inf
        return lower, upper

    def velocity_limits(self) -> np.ndarray:
        """Joint speed limits [rad/s or m/s], shape (nv,); inf where the URDF gives none (0)."""
        lim = np.array(self.model.velocityLimit, dtype=float)
        return np.where(lim > 0, lim, np.inf)

    def effort_limits(self) -> np.ndarray:
        """Joint effort limits [N m or N], shape (nv,); inf where the URDF gives none (0)."""
        lim = np.array(self.model.effortLimit, dtype=float)
        return np.where(lim > 0, lim, np.inf)

    def data(self) -> pin.Data:
        """A fresh ``pin.Data`` for this model (each user owns its own)."""
        return self.model.createData()

    def geometry_model(self, kind: str = "visual") -> pin.GeometryModel:
        """The URDF's visual or collision geometry, matching :attr:`model` (locked joints merged).

        Mesh paths ``package://NAME/...`` are searched in :attr:`package_dirs`, and
        relative paths against them too (the URDF's folder is one of them).

        Args:
            kind: "visual" or "collision".

        Raises:
            RobotFileError: no URDF behind the robot, or a mesh that cannot be found
                (the message names it and the folders searched).
        """
        kinds = {"visual": pin.GeometryType.VISUAL, "collision": pin.GeometryType.COLLISION}
        if kind not in kinds:
            raise ValueError(f"kind: expected 'visual' or 'collision', got {kind!r}")
        if self.urdf_path is None:
            raise RobotFileError(f"robot {self.name!r} has no URDF file to load {kind} geometry from")
        full, q_full = self.unlocked if self.unlocked is not None else (self.model, self.q_ref)
        try:
            geom = pin.buildGeomFromUrdf(full, str(self.urdf_path), kinds[kind], package_dirs=list(self.package_dirs))
        except (ValueError, RuntimeError, OSError) as err:
            searched = ", ".join(self.package_dirs) or "none"
            raise RobotFileError(
                f"cannot load its {kind} geometry: {err} (package dirs searched: {searched}; add --package-dir DIR)",
                path=str(self.urdf_path),
            ) from err
        if self.unlocked is not None:
            ids = [full.getJointId(name) for name in self.locked_joints]
            _, geom = pin.buildReducedModel(full, geom, ids, q_full)
        return geom

    def describe(self) -> dict[str, Any]:
        """Plain facts about the robot, for summaries."""
        return {
            "name": self.name,
            "source": self.source,
            "nq": self.nq,
            "nv": self.nv,
            "joints": self.joint_names,
            "locked_joints": list(self.locked_joints),
            "gravity_m_s2": self.gravity.tolist(),
        }


def _gravity_vector(gravity: float | Sequence[float]) -> np.ndarray:
    try:
        g = np.atleast_1d(np.asarray(gravity, dtype=float))
    except (TypeError, ValueError):
        g = np.array([np.nan])
    if g.shape == (1,) and np.isfinite(g[0]) and g[0] >= 0:
        return np.array([0.0, 0.0, -g[0]])
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise InvalidConfig(
            "gravity", f"expected a magnitude ≥ 0 [m/s²] (along −z) or a 3-vector of finite numbers, got {gravity!r}"
        )
    return g


def _check_fixed_base(model: pin.Model, source: str) -> None:
    for jid in range(1, model.njoints):
        kind = model.joints[jid].shortname()
        if kind in _FLOATING_JOINTS:
            raise RobotFileError(
                f"joint {model.names[jid]!r} is a {kind.removeprefix('JointModel')} joint: ctc controls "
                "fixed-base manipulators only (fix the base in the URDF)",
                path=source,
                joint=model.names[jid],
            )
    if model.nv == 0:
        raise RobotFileError("the robot has no movable joint", path=source)


def _build_from_urdf(
    path: Path, dirs: Sequence[str], lock: Sequence[str], *, mimic: bool, balance_inertia: bool
) -> tuple[pin.Model, list[str]]:
    """Check the file (:mod:`ctc.urdf.validation`: Pinocchio's parser lets some errors through), then build it.

    ``dirs`` are the mesh folders of :func:`ctc.urdf.meshes.mesh_package_dirs`. The model
    is compared with what the check read (:func:`ctc.urdf.build.build_model`).
    """
    from ctc.mimic import fold_mimic_friction
    from ctc.urdf.build import build_model
    from ctc.urdf.validation import check_urdf_text, read_urdf_file

    check = check_urdf_text(
        read_urdf_file(path),
        source=str(path),
        base_dir=path.parent,
        package_dirs=dirs,
        lock=lock,
        mimic=mimic,
        balance_inertia=balance_inertia,
    )
    model, messages = build_model(check.urdf, path, mimic=mimic)
    followers = {j.name: (j.damping, j.friction) for j in check.urdf.joints if j.mimic is not None}
    if mimic and followers:
        fold_mimic_friction(model, followers)  # the follower's <dynamics> onto its leader: Jᵀ D J
    return model, [*check.warnings, *messages]


def reference_configuration(model: pin.Model, q: ArrayLike | None = None) -> tuple[np.ndarray, list[str]]:
    """A reference configuration inside the joint limits, and what had to be moved.

    Starts from ``q`` (default Pinocchio's neutral one); a joint whose value lies outside its
    position limits is put at the middle of its range, and a warning says so.
    """
    q_ref = pin.neutral(model) if q is None else np.array(q, dtype=float)
    lower, upper = np.asarray(model.lowerPositionLimit), np.asarray(model.upperPositionLimit)
    moved = []
    for jid in range(1, model.njoints):
        j = model.joints[jid]
        if j.nq != j.nv:
            continue
        for i in range(j.idx_q, j.idx_q + j.nq):
            lo, hi = lower[i], upper[i]
            if np.isfinite(lo) and np.isfinite(hi) and hi > lo and not lo <= q_ref[i] <= hi:
                moved.append(
                    f"joint {model.names[jid]!r}: reference value {q_ref[i]:.6g} lies outside its limits "
                    f"[{lo:.6g}, {hi:.6g}]; using the middle of the range, {(lo + hi) / 2:.6g}"
                )
                q_ref[i] = (lo + hi) / 2
    return q_ref, moved


def _tool_frame(model: pin.Model) -> str | None:
    """The last frame of the model that is not a joint frame (a tool or end-effector body)."""
    names = [f.name for f in model.frames if f.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME)]
    for preferred in ("tool", "ee_link", "tool0", "panda_hand_tcp", "panda_hand"):
        if preferred in names:
            return preferred
    return names[-1] if names else None


def _lock(
    model: pin.Model, q_ref: np.ndarray, lock: Sequence[str], source: str
) -> tuple[pin.Model, np.ndarray, tuple[str, ...]]:
    """The reduced model with ``lock`` locked at ``q_ref``, its reference configuration, and the joints locked.

    Locking a joint that mimic joints follow locks them too (Pinocchio cannot keep a
    mimic of a locked joint): they are added after the joints given.
    """
    if not lock:
        return model, q_ref, ()
    known = list(model.names)[1:]
    fixed = [f.name for f in model.frames if f.type == pin.FrameType.FIXED_JOINT]
    ids = []
    for name in lock:
        if name not in known:
            if name in fixed:
                raise RobotFileError(
                    f"cannot lock joint {name!r}: it is fixed in the URDF (already rigid, nothing to lock)",
                    path=source,
                    joint=name,
                )
            close = difflib.get_close_matches(name, known, n=5, cutoff=0.3) or known
            raise RobotFileError(
                f"cannot lock joint {name!r}: no such joint (joints: {', '.join(close)})", path=source, joint=name
            )
        ids.append(model.getJointId(name))
    for primary, mimic in zip(model.mimicked_joints, model.mimicking_joints, strict=True):
        if primary in ids and mimic not in ids:
            ids.append(mimic)
    reduced = pin.buildReducedModel(model, sorted(set(ids)), q_ref)
    if reduced.nv == 0:
        raise RobotFileError(f"locking {', '.join(lock)} leaves no movable joint", path=source)
    # The reference configuration of the joints that remain, in their order.
    slices = []
    for name in list(reduced.names)[1:]:
        j = model.joints[model.getJointId(name)]
        slices.append(q_ref[j.idx_q : j.idx_q + j.nq])
    q_red = np.concatenate(slices)
    return reduced, q_red, tuple(model.names[i] for i in dict.fromkeys(ids))


def robot_names() -> list[str]:
    """Names that :func:`load_robot` accepts besides file paths (example-robot-data needs its extra)."""
    names = [TWO_LINK]
    try:
        from example_robot_data.robots_loader import ROBOTS
    except ImportError:
        return names
    return names + sorted(ROBOTS)


def _load_example_robot(name: str) -> tuple[pin.Model, np.ndarray, Path | None]:
    """Model, reference configuration (the SRDF's posture) and URDF file of an example-robot-data robot."""
    try:
        import example_robot_data
        from example_robot_data.robots_loader import ROBOTS
    except ImportError as err:
        raise RobotNotFound(
            name,
            hint="robots by name need example-robot-data: pip install 'ctc[robots]'; or pass a URDF file path",
        ) from err
    if name not in ROBOTS:
        choices = difflib.get_close_matches(name, [TWO_LINK, *ROBOTS], n=5, cutoff=0.5)
        raise RobotNotFound(name, choices, hint="'ctc robots' lists the names; or pass a URDF file path")
    try:
        wrapper = example_robot_data.load(name)
    except (ValueError, RuntimeError, OSError, ImportError) as err:
        raise RobotFileError(f"example-robot-data cannot load it: {err}", path=name) from err
    urdf_text = getattr(wrapper, "urdf", None)
    urdf = Path(urdf_text).resolve() if urdf_text and Path(urdf_text).is_file() else None
    if ROBOTS[name].free_flyer:
        hint = f"; its URDF loads with a fixed base: --robot {urdf}" if urdf is not None else ""
        raise RobotFileError(
            "example-robot-data gives it a floating base (FreeFlyer root joint): ctc controls fixed-base "
            f"manipulators only{hint}",
            path=name,
        )
    q0 = getattr(wrapper, "q0", None)
    q_ref = np.array(q0, dtype=float) if q0 is not None else pin.neutral(wrapper.model)
    return wrapper.model, q_ref, urdf


def _from_erd_model(model: pin.Model, erd_model: pin.Model, erd_q: np.ndarray) -> np.ndarray:
    """Copy example-robot-data's reference posture and rotor parameters onto our build of the same URDF, by joint name.

    Returns:
        the reference configuration for ``model``, shape (model.nq,).
    """
    q_ref = pin.neutral(model)
    armature, rotor, gear = (
        np.array(getattr(model, k), dtype=float) for k in ("armature", "rotorInertia", "rotorGearRatio")
    )
    for jid in range(1, model.njoints):
        j, name = model.joints[jid], model.names[jid]
        if j.nq == 0 or not erd_model.existJointName(name):
            continue  # a mimic joint follows its joint
        e = erd_model.joints[erd_model.getJointId(name)]
        q_ref[j.idx_q : j.idx_q + j.nq] = erd_q[e.idx_q : e.idx_q + e.nq]
        for ours, theirs in (
            (armature, erd_model.armature),
            (rotor, erd_model.rotorInertia),
            (gear, erd_model.rotorGearRatio),
        ):
            ours[j.idx_v : j.idx_v + j.nv] = np.asarray(theirs)[e.idx_v : e.idx_v + e.nv]
    model.armature, model.rotorInertia, model.rotorGearRatio = armature, rotor, gear
    return q_ref


def _check_package_dirs(dirs: Sequence[str]) -> None:
    for d in dirs:
        if not Path(d).expanduser().is_dir():
            what = "is a file, expected a folder" if Path(d).expanduser().exists() else "no such folder"
            raise RobotFileError(f"package dir (--package-dir): {what}", path=d)


def load_robot(
    source: str | os.PathLike[str] = TWO_LINK,
    *,
    gravity: float | Sequence[float] | None = None,
    lock: Sequence[str] = (),
    package_dirs: Sequence[str | os.PathLike[str]] = (),
    mimic: bool = True,
    balance_inertia: bool = False,
) -> Robot:
    """Load a fixed-base robot into Pinocchio.

    A URDF (a file, or the one behind an example-robot-data name) is checked first
    (:mod:`ctc.urdf.validation`), and Pinocchio's model of it compared with what the
    check read (:mod:`ctc.urdf.agreement`).

    Args:
        source: ``"two_link"`` (the paper's arm, ``robots/two_link.urdf``), a URDF file
            path, or an example-robot-data name (``"panda"``, ``"ur5"``...).
        gravity: magnitude [m/s²] along −z, or a 3-vector [m/s²]. Default 9.8 for the
            paper's arm (as in the paper's listing), 9.81 for any other robot.
        lock: joint names to lock at their reference value (Pinocchio's reduced model);
            locking a joint that mimic joints follow locks them too.
        package_dirs: folders searched first for the meshes (``package://`` and relative
            paths); the URDF's folder and the ancestors holding its packages follow
            (see :func:`ctc.urdf.meshes.mesh_package_dirs`). Each must exist.
        mimic: build ``<mimic>`` joints as Pinocchio mimic joints (q = multiplier · q_joint
            + offset, no DoF of their own; e.g. the Panda's second finger); False: as
            independent joints. A mimic joint's ``<dynamics damping friction>`` is added to its
            leader's (:func:`ctc.mimic.fold_mimic_friction`). Pinocchio 4.1's ``aba``,
            ``computeMinverse``, Cholesky, energies and regressor refuse models with mimic joints
            and its ``computeCoriolisMatrix`` is wrong on them: :mod:`ctc.mimic` gives C and the
            energies.
        balance_inertia: nudge principal moments that miss the triangle inequality by at
            most 1 % (:data:`ctc.urdf.inertia.BALANCE_RTOL`; CAD round-off) to the nearest
            valid ones, a warning per link, instead of refusing the file.

    Returns:
        the :class:`Robot`.

    Raises:
        RobotNotFound: the name is not known (close matches listed).
        RobotFileError: the file is missing or invalid, has a floating base (also when
            example-robot-data adds one) or no movable joint, a package dir does not
            exist, or a joint to lock does not exist or is fixed.
        InvalidConfig: a gravity that is not a magnitude ≥ 0 or a finite 3-vector.
    """
    src = os.fspath(source)
    dirs = tuple(os.fspath(d) for d in package_dirs)
    _check_package_dirs(dirs)
    looks_like_file = src.endswith((".urdf", ".xml", ".xacro")) or os.sep in src or Path(src).is_file()
    q_ref: np.ndarray | None = None
    urdf: Path | None
    warnings: list[str] = []
    if src == TWO_LINK or looks_like_file:
        urdf = two_link_urdf_path() if src == TWO_LINK else Path(src).expanduser().resolve()
        dirs = mesh_package_dirs(urdf, dirs)
        model, warnings = _build_from_urdf(urdf, dirs, lock, mimic=mimic, balance_inertia=balance_inertia)
        name = TWO_LINK if src == TWO_LINK else model.name or urdf.stem
    else:
        erd_model, q_ref, urdf = _load_example_robot(src)
        dirs = mesh_package_dirs(urdf, dirs) if urdf is not None else dirs
        if urdf is not None:
            model, warnings = _build_from_urdf(urdf, dirs, lock, mimic=mimic, balance_inertia=balance_inertia)
            q_ref = _from_erd_model(model, erd_model, q_ref)
        else:
            model = erd_model
        name = src
    _check_fixed_base(model, src)
    default_g = PAPER_GRAVITY if src == TWO_LINK else DEFAULT_GRAVITY
    g = _gravity_vector(default_g if gravity is None else gravity)
    q_ref, moved = reference_configuration(model, q_ref)
    warnings = [*warnings, *moved]
    unlocked = (model, q_ref) if lock else None
    model, q_ref, locked = _lock(model, q_ref, lock, src)
    model.gravity = pin.Motion(np.concatenate([g, np.zeros(3)]))
    magnitude = _finite_magnitude(g, gravity)
    resolved = src if src == TWO_LINK or urdf is None or not looks_like_file else os.fspath(urdf)
    spec = RobotSpec(
        source=resolved,
        gravity=magnitude if gravity is None or np.ndim(gravity) == 0 else tuple(float(x) for x in g),
        lock=tuple(lock),
        package_dirs=tuple(os.fspath(Path(d).expanduser().resolve()) for d in package_dirs),
        balance_inertia=balance_inertia,
        mimic=mimic,
    )
    return Robot(
        model=model,
        name=name,
        source=resolved,
        urdf_path=urdf,
        package_dirs=dirs,
        q_ref=q_ref,
        locked_joints=locked,
        tool_frame=_tool_frame(model),
        unlocked=unlocked,
        warnings=tuple(warnings),
        spec=spec,
    )


def _finite_magnitude(g: np.ndarray, given: object) -> float:
    """|g| [m/s²], refused when not finite (``gravity = 1e300`` on every axis gives |g| = inf).

    Raises:
        InvalidConfig: key ``robot.gravity``, with the value given and the magnitude.
    """
    with np.errstate(over="ignore"):
        magnitude = float(np.linalg.norm(g))
    if not math.isfinite(magnitude):
        raise InvalidConfig("robot.gravity", f"{given!r} gives |g| = {magnitude}: expected a finite magnitude")
    return magnitude


def available_robots() -> list[dict[str, Any]]:
    """The robots that load here by name, as :meth:`Robot.describe` facts, ``two_link`` first.

    Tries every example-robot-data name whose loader does not add a floating base
    (those are refused by :func:`load_robot` anyway) and keeps the ones that load as
    fixed-base robots. Slow (seconds per robot: each loads its meshes); nothing is cached.
    """
    found = [load_robot(TWO_LINK).describe()]
    try:
        from example_robot_data.robots_loader import ROBOTS
    except ImportError:
        return found
    for name in sorted(ROBOTS):
        if ROBOTS[name].free_flyer:
            continue
        try:
            found.append(load_robot(name).describe())
        except (CtcError, ValueError, RuntimeError, OSError):
            continue
    return found
