"""Link inertias: a static base's placeholder is ignored with a warning; almost-valid moments can be balanced."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from urdf_text import arm, joint, link, robot, rotated

from ctc.exceptions import RobotFileError
from ctc.robot import load_robot
from ctc.urdf.inertia import BALANCE_RTOL, balanced_moments
from ctc.urdf.validation import validate_urdf_text

# A pybullet-style cart-pole: the static rail has mass 0 and an inertia ("static base").
CART_POLE = robot(
    link("world", inertial=False),
    link("slideBar", mass=0, inertia=(1, 0, 0, 1, 0, 1), com="0 0 0"),
    link("cart", mass=1, com="0 0 0"),
    link("pole", mass=0.1, com="0 0 0.5"),
    joint("world_to_rail", "world", "slideBar", kind="fixed", xyz="0 0 0"),
    joint("slider_to_cart", "slideBar", "cart", kind="prismatic", axis="1 0 0", xyz="0 0 0"),
    joint("cart_to_pole", "cart", "pole", kind="continuous", xyz="0 0 0"),
)


def test_a_static_base_with_mass_0_and_an_inertia_is_a_warning():
    """The massless rail welded to the root: one warning naming it, the robot passes."""
    (warning,) = validate_urdf_text(CART_POLE)
    assert "'slideBar'" in warning and "mass is 0 kg" in warning and "welded to the root and never moves" in warning


def test_the_root_link_itself_with_mass_0_and_an_inertia_is_a_warning():
    """The same inertial on the root link: a warning saying it is the root."""
    text = robot(link("base", mass=0), link("l1"), joint("j1", "base", "l1"))
    (warning,) = validate_urdf_text(text)
    assert "'base'" in warning and "the root and never moves" in warning


def test_the_ignored_inertial_does_not_change_the_dynamics(tmp_path):
    """The cart-pole loads; its M(q) equals that of the same file without the rail's inertial (to 1e-15)."""
    path, plain = tmp_path / "cart.urdf", tmp_path / "plain.urdf"
    path.write_text(CART_POLE)
    plain.write_text(
        CART_POLE.replace(
            link("slideBar", mass=0, inertia=(1, 0, 0, 1, 0, 1), com="0 0 0"), link("slideBar", inertial=False)
        )
    )
    a, b = load_robot(path), load_robot(plain)
    q = pin.integrate(a.model, a.q_ref, np.array([0.3, 0.7]))
    np.testing.assert_allclose(pin.crba(a.model, a.data(), q), pin.crba(b.model, b.data(), q), rtol=0, atol=1e-15)
    assert len(a.warnings) == 1 and not b.warnings


def test_the_same_inertial_on_a_moving_link_is_still_refused():
    """Mass 0 with an inertia on a link that moves is refused, naming it."""
    with pytest.raises(RobotFileError, match="'l2': mass is 0 kg but the inertia is not zero"):
        validate_urdf_text(arm(mass=0.0))


def test_other_bad_inertials_welded_to_the_root_are_warnings_too():
    """A non-PSD inertia on a fixed sensor link on the base: a warning, not a refusal (it never moves)."""
    text = robot(
        link("base", inertial=False),
        link("antenna", inertia=rotated((-1e-4, 1.0, 1.0))),
        link("l1"),
        joint("a", "base", "antenna", kind="fixed"),
        joint("j1", "base", "l1"),
    )
    (warning,) = validate_urdf_text(text)
    assert "'antenna'" in warning and "not positive semi-definite" in warning


# ------------------------------------------------------------ balancing


def test_the_triangle_error_names_the_option_and_the_miss():
    """A 0.7 % miss (the xArm6's link2): the refusal says by how much and names --balance-inertia."""
    with pytest.raises(RobotFileError) as err:
        validate_urdf_text(arm(inertia=rotated((1.0, 1.0, 2.014))))
    assert "off by 0.70%" in str(err.value) and "--balance-inertia" in str(err.value)


def test_balancing_restores_the_inequality_with_the_smallest_change():
    """The balanced moments meet a + b = c; the change is (c − a − b)/3 on each moment, axes kept (1e-12)."""
    moments = np.array([1.0, 1.0, 2.014])
    r = pin.rpy.rpyToMatrix(0.3, -0.7, 1.1)
    new, miss = balanced_moments(r @ np.diag(moments) @ r.T)
    assert miss == pytest.approx(0.014 / 2.014, rel=1e-12)
    d = 0.014 / 3
    np.testing.assert_allclose(r.T @ new @ r, np.diag([1 + d, 1 + d, 2.014 - d]), rtol=0, atol=1e-12)


def test_balance_inertia_loads_the_corrected_robot_and_reports_it(tmp_path):
    """load_robot(balance_inertia=True): one warning with old and new moments; Pinocchio's link has the new ones."""
    path = tmp_path / "r.urdf"
    path.write_text(arm(inertia=rotated((1.0, 1.0, 2.014))))
    robot_ = load_robot(path, balance_inertia=True)
    (warning,) = robot_.warnings
    assert "'l2'" in warning and "0.70%" in warning and "balanced to" in warning
    moments = np.linalg.eigvalsh(robot_.model.inertias[2].inertia)
    assert moments[0] + moments[1] == pytest.approx(moments[2], rel=1e-12)


def test_balancing_leaves_larger_misses_refused():
    """A 4.8 % miss is beyond BALANCE_RTOL: still refused, saying so."""
    assert BALANCE_RTOL == 0.01
    with pytest.raises(RobotFileError, match="more than the 1% that --balance-inertia would nudge"):
        validate_urdf_text(arm(inertia=rotated((1.0, 1.0, 2.1))), balance_inertia=True)


def test_balancing_does_nothing_to_valid_inertias():
    """balance_inertia=True leaves a valid file as it is (no warning)."""
    assert validate_urdf_text(arm(), balance_inertia=True) == []
