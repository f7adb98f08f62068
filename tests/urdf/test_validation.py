"""URDF validation: every class of bad input is refused by name; real robot files pass."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from lxml import etree
from urdf_text import arm, joint, link, robot, rotated

from ctc.exceptions import CtcError, RobotFileError
from ctc.robot import load_robot, two_link_urdf_path
from ctc.urdf.mass_matrix import configurations, mass_matrix
from ctc.urdf.parse import movable_joints, parse_urdf
from ctc.urdf.tree import check_tree
from ctc.urdf.validation import validate_urdf_file, validate_urdf_text


def refused(text: str, **kwargs: object) -> RobotFileError:
    with pytest.raises(RobotFileError) as info:
        validate_urdf_text(text, **kwargs)
    return info.value


# ------------------------------------------------------------ valid files


def test_the_tiny_arm_is_valid():
    """The builder's two-link arm passes (so each refusal below is due to its one change)."""
    assert validate_urdf_text(arm()) == []


def test_committed_two_link_urdf_is_valid():
    """robots/two_link.urdf passes without warnings."""
    assert validate_urdf_file(two_link_urdf_path()) == []


@pytest.mark.parametrize("name", ["ur5", "panda", "double_pendulum_continuous"])
def test_example_robot_data_urdfs_are_valid(name):
    """The URDFs of example-robot-data raise nothing (mesh warnings allowed)."""
    from example_robot_data.robots_loader import ROBOTS

    loader = ROBOTS[name]()
    warnings = validate_urdf_file(Path(loader.df_path), package_dirs=[loader.model_path])
    assert all("visuals will be skipped" in w for w in warnings)


def test_mesh_resolution_agrees_with_pinocchio():
    """package:// meshes resolve exactly when Pinocchio's geometry loader finds them too."""
    from example_robot_data.robots_loader import ROBOTS

    loader = ROBOTS["ur5"]()
    model = pin.buildModelFromUrdf(loader.df_path)
    good, bad = str(Path(loader.model_path).parent.parent), str(loader.model_path)
    assert validate_urdf_file(Path(loader.df_path), package_dirs=[good]) == []
    pin.buildGeomFromUrdf(model, loader.df_path, pin.GeometryType.VISUAL, package_dirs=[good])
    warnings = validate_urdf_file(Path(loader.df_path), package_dirs=[bad])
    assert any("'base_link'" in w and "base.dae" in w for w in warnings)
    with pytest.raises(ValueError, match="could not be found"):
        pin.buildGeomFromUrdf(model, loader.df_path, pin.GeometryType.VISUAL, package_dirs=[bad])


@pytest.mark.parametrize("mimic", [True, False])
def test_mass_matrix_equals_pinocchio_crba(mimic):
    """The M(q) behind the singularity check equals pin.crba on ur5 and panda, mimic fingers or not (rel. 1e-12)."""
    from example_robot_data.robots_loader import ROBOTS

    for name in ("ur5", "panda"):
        path = ROBOTS[name]().df_path
        urdf = parse_urdf(Path(path).read_bytes(), path, mimic=mimic)
        check_tree(urdf)
        model = pin.buildModelFromUrdf(path, mimic=mimic)
        order = [model.joints[model.getJointId(j.name)].idx_v for j in movable_joints(urdf)]
        assert sorted(order) == list(range(model.nv))
        for q in configurations(urdf):
            q_pin = np.zeros(model.nq)  # all nq = 1 here; a mimic joint has none
            for i in range(1, model.njoints):
                if model.joints[i].nq:
                    q_pin[model.joints[i].idx_q] = q[model.names[i]]
            m_pin = pin.crba(model, model.createData(), q_pin)
            m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
            mine = mass_matrix(urdf, q)
            np.testing.assert_allclose(mine, m_pin[np.ix_(order, order)], rtol=0, atol=1e-12 * np.abs(m_pin).max())


# ------------------------------------------------------------ the file and the XML


def test_missing_file_is_named(tmp_path):
    """A path that does not exist is refused, naming it."""
    path = tmp_path / "nope.urdf"
    err = refused_file(path)
    assert str(path) in str(err) and "no such file" in str(err)


def test_folder_instead_of_file(tmp_path):
    """A folder given as the URDF is refused, naming it."""
    err = refused_file(tmp_path)
    assert str(tmp_path) in str(err) and "is a folder" in str(err)


def refused_file(path: Path) -> RobotFileError:
    with pytest.raises(RobotFileError) as info:
        validate_urdf_file(path)
    return info.value


def test_unreadable_file_is_named(tmp_path, monkeypatch):
    """A file that cannot be read is refused with the OS reason."""
    path = tmp_path / "r.urdf"
    path.write_text(arm())

    def deny(self):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(Path, "read_bytes", deny)
    err = refused_file(path)
    assert str(path) in str(err) and "Permission denied" in str(err)


def test_not_xml_gives_line_and_column():
    """Broken XML is refused with the line and column of the problem."""
    err = refused('<robot name="r">\n<link name="a">\n</robot>')
    assert "not XML" in str(err) and "line 3" in str(err) and "column" in str(err)


def test_root_must_be_robot():
    """XML whose root is not <robot> is refused, naming what it is."""
    assert "<sdf>" in str(refused('<sdf version="1.6"/>'))


def test_robot_needs_a_name():
    """<robot> without a name is refused (urdfdom refuses it too)."""
    assert "name attribute" in str(refused("<robot>" + link("a") + "</robot>"))


# ------------------------------------------------------------ the tree


def test_joint_to_missing_link_names_both():
    """A joint whose child link does not exist names the joint and the link."""
    err = refused(robot(link("base"), link("l1"), joint("j1", "base", "l1"), joint("j2", "l1", "ghost")))
    assert "'j2'" in str(err) and "'ghost'" in str(err)
    assert (err.joint, err.link) == ("j2", "ghost")


def test_link_with_two_parents():
    """A link that is the child of two joints is refused, naming it and both joints."""
    err = refused(
        robot(
            link("base"),
            link("a"),
            link("b"),
            joint("j1", "base", "b"),
            joint("j2", "a", "b"),
            joint("j3", "base", "a"),
        )
    )
    assert "'b'" in str(err) and "'j1'" in str(err) and "'j2'" in str(err) and err.link == "b"


def test_cycle_without_root():
    """Joints that form a closed loop over all links leave no root link."""
    assert "cycle" in str(refused(robot(link("a"), link("b"), joint("j1", "a", "b"), joint("j2", "b", "a"))))


def test_cycle_beside_the_root():
    """A loop not connected to the root is refused, naming its links."""
    err = refused(robot(link("base"), link("a"), link("b"), joint("j1", "a", "b"), joint("j2", "b", "a")))
    assert "not connected" in str(err) and ("a, b" in str(err) or "b, a" in str(err))


def test_two_roots():
    """Two separate trees are refused, naming the roots."""
    err = refused(robot(link("base"), link("a"), link("other"), joint("j1", "base", "a")))
    assert "2 root links" in str(err) and "other" in str(err)


def test_all_fixed():
    """A robot whose joints are all fixed is refused."""
    assert "no movable joint" in str(refused(robot(link("base"), link("a"), joint("j1", "base", "a", kind="fixed"))))


def test_duplicate_link():
    """Two links with one name are refused, naming it."""
    assert "'l1' is defined twice" in str(
        refused(robot(link("base"), link("l1"), link("l1"), joint("j1", "base", "l1")))
    )


# ------------------------------------------------------------ attributes and numbers


@pytest.mark.parametrize(
    ("text", "named"),
    [
        (arm().replace(' type="revolute"', "", 1), "missing type"),
        (arm().replace('<parent link="l1"/>', "<parent/>"), "<parent link=...>"),
        (arm().replace('<child link="l2"/>', "<child/>"), "<child link=...>"),
        (arm().replace('<mass value="1.0"/>', "<mass/>", 1), "<mass value=...>"),
        (arm().replace('ixy="0.0" ', "", 1), "misses ixy"),
        (arm().replace('<limit lower="-3" upper="3" effort="10" velocity="5"/>', "", 1), "needs <limit"),
        (arm().replace('effort="10" ', "", 1), "effort: missing"),
    ],
)
def test_missing_required_attribute_is_named(text, named):
    """A missing joint type, parent/child link, mass value, inertia entry or limit is named."""
    assert named in str(refused(text))


def test_unknown_joint_type():
    """An unknown joint type is refused, naming the joint, the type and the valid ones."""
    err = refused(arm().replace('type="revolute"', 'type="hinge"', 1))
    assert "'j1'" in str(err) and "'hinge'" in str(err) and "continuous" in str(err)


def test_floating_joint():
    """A floating joint is refused by name (ctc is for fixed-base arms)."""
    err = refused(robot(link("world", inertial=False), link("body"), joint("free", "world", "body", kind="floating")))
    assert "'free'" in str(err) and "fixed-base" in str(err)


@pytest.mark.parametrize("mass", ["-1.0", "nan", "inf", "abc", "1_0", "1e400", "0x10"])
def test_bad_mass_names_the_link(mass):
    """Negative, non-finite or non-numeric masses are refused, naming the link and the value."""
    err = refused(arm(mass=mass))
    assert "'l2'" in str(err) and mass in str(err) and err.link == "l2"


def test_zero_mass_with_inertia():
    """Zero mass with a non-zero inertia is refused (no body has it)."""
    assert "mass is 0 kg" in str(refused(arm(mass=0.0)))


def test_point_mass_and_massless_links_are_fine():
    """Zero inertia with a positive mass (a point mass off the axis) is a valid body."""
    assert validate_urdf_text(arm(inertia=(0, 0, 0, 0, 0, 0))) == []


@pytest.mark.parametrize(
    ("moments", "ok"),
    [
        ((1.0, 2.0, 2.5), True),
        ((1.0, 1.0, 2.0), True),  # a thin disc: a + b = c exactly
        ((1.0, 1.0, 2.0 * (1 + 1e-6)), False),  # triangle broken by 1e-6 relative
        ((-0.01, 1.0, 1.0), False),  # not positive semi-definite
        ((0.1, 0.1, 1.0), False),
    ],
)
def test_inertia_psd_and_triangle_inequality(moments, ok):
    """Principal moments must be ≥ 0 and satisfy a + b ≥ c, in any frame (tolerance 1e-9 relative)."""
    text = arm(inertia=rotated(moments))
    if ok:
        assert validate_urdf_text(text) == []
    else:
        err = refused(text)
        assert "'l2'" in str(err) and ("triangle" in str(err) or "semi-definite" in str(err))


def test_non_finite_origin():
    """A NaN in a joint origin is refused, naming the joint."""
    err = refused(arm().replace('<origin xyz="0 0 -0.3"/>', '<origin xyz="0 nan -0.3"/>', 1))
    assert "'j1'" in str(err) and "nan" in str(err)


def test_zero_axis():
    """A movable joint with a zero axis is refused (Pinocchio would accept it)."""
    head, tail = arm().rsplit('<axis xyz="0 1 0"/>', 1)
    err = refused(head + '<axis xyz="0 0 0"/>' + tail)
    assert "'j2'" in str(err) and "must not be zero" in str(err)


# ------------------------------------------------------------ singular M(q)


def test_joint_that_moves_no_mass():
    """A movable joint followed only by massless links is named: M(q) would be singular."""
    text = robot(
        link("base", inertial=False),
        link("l1"),
        link("finger", inertial=False),
        joint("j1", "base", "l1"),
        joint("grip", "l1", "finger", kind="prismatic"),
    )
    err = refused(text)
    assert "'grip'" in str(err) and "moves no mass" in str(err) and err.joint == "grip"


def test_locked_massless_joint_passes():
    """The same file passes when that joint is to be locked; locking all is refused."""
    text = robot(
        link("base", inertial=False),
        link("l1"),
        link("finger", inertial=False),
        joint("j1", "base", "l1"),
        joint("grip", "l1", "finger", kind="prismatic"),
    )
    assert validate_urdf_text(text, lock=["grip"]) == []
    assert "after locking" in str(refused(text, lock=["grip", "j1"]))


def test_massless_frame_link_is_fine():
    """A massless tool frame on a fixed joint carries nothing and is fine."""
    text = robot(
        link("base", inertial=False),
        link("l1"),
        link("tool", inertial=False),
        joint("j1", "base", "l1"),
        joint("t", "l1", "tool", kind="fixed"),
    )
    assert validate_urdf_text(text) == []


def test_point_mass_on_the_axis():
    """A revolute joint moving only a point mass on its axis is named (M = m·0² = 0)."""
    text = robot(
        link("base", inertial=False),
        link("l1", inertia=(0,) * 6, com="0 0 0.2"),
        joint("j1", "base", "l1", axis="0 0 1"),
    )
    err = refused(text)
    assert "'j1'" in str(err) and "no inertia about its axis" in str(err)


def test_point_mass_off_the_axis_is_fine():
    """The same point mass 0.2 m off the axis gives M = m d² > 0 and passes."""
    text = robot(
        link("base", inertial=False),
        link("l1", inertia=(0,) * 6, com="0.2 0 0"),
        joint("j1", "base", "l1", axis="0 0 1"),
    )
    assert validate_urdf_text(text) == []


def test_coaxial_joints():
    """Two coaxial revolute joints at one point, with the mass after both, make M singular."""
    text = robot(
        link("base", inertial=False),
        link("mid", inertial=False),
        link("l2"),
        joint("j1", "base", "mid", xyz="0 0 0"),
        joint("j2", "mid", "l2", xyz="0 0 0"),
    )
    err = refused(text)
    assert "j1" in str(err) and "j2" in str(err) and "singular" in str(err)


def test_singular_at_zero_only_warns():
    """Two joints moving one point mass: singular when stretched (q2 = 0) only, so a warning."""
    text = robot(
        link("base", inertial=False),
        link("l1", inertial=False),
        link("l2", inertia=(0,) * 6, com="0 0 -0.2"),
        joint("j1", "base", "l1"),
        joint("j2", "l1", "l2"),
    )
    warnings = validate_urdf_text(text)
    assert len(warnings) == 1 and "q = 0" in warnings[0]


# ------------------------------------------------------------ meshes


def with_mesh(filename: str) -> str:
    visual = f'<visual><geometry><mesh filename="{filename}"/></geometry></visual>'
    return arm().replace("</inertial></link>", "</inertial>" + visual + "</link>", 1)


def test_missing_mesh_is_a_warning_naming_link_and_file(tmp_path):
    """An unresolvable mesh gives one warning naming the link, the file and the folders searched, not an error."""
    path = tmp_path / "r.urdf"
    path.write_text(with_mesh("meshes/gone.stl"))
    (warning,) = validate_urdf_file(path)
    assert "'l1'" in warning and "meshes/gone.stl" in warning and "visuals will be skipped" in warning
    assert f"(searched {tmp_path})" in warning


def test_a_package_dir_may_be_the_package_itself_or_its_parent(tmp_path):
    """--package-dir .../mypkg (the package itself) or its parent: package://mypkg/... resolves either way."""
    (tmp_path / "mypkg" / "meshes").mkdir(parents=True)
    (tmp_path / "mypkg" / "meshes" / "a.stl").write_bytes(b"solid a\nendsolid a\n")
    path = tmp_path / "elsewhere" / "r.urdf"
    path.parent.mkdir()
    path.write_text(with_mesh("package://mypkg/meshes/a.stl"))
    assert validate_urdf_file(path, package_dirs=[str(tmp_path / "mypkg")]) == []
    assert validate_urdf_file(path, package_dirs=[str(tmp_path)]) == []
    (warning,) = validate_urdf_file(path)
    assert "give --package-dir DIR, DIR being the package folder 'mypkg' itself or the folder that holds it" in warning


def test_relative_and_package_meshes_resolve(tmp_path):
    """Meshes next to the URDF, and package://pkg/... under a package dir, give no warning."""
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "a.stl").write_bytes(b"solid a\nendsolid a\n")
    (tmp_path / "pkgs" / "mypkg").mkdir(parents=True)
    (tmp_path / "pkgs" / "mypkg" / "b.stl").write_bytes(b"solid b\nendsolid b\n")
    rel, pkg = tmp_path / "rel.urdf", tmp_path / "pkg.urdf"
    rel.write_text(with_mesh("meshes/a.stl"))
    pkg.write_text(with_mesh("package://mypkg/b.stl"))
    assert validate_urdf_file(rel) == []
    assert validate_urdf_file(pkg, package_dirs=[str(tmp_path / "pkgs")]) == []
    assert len(validate_urdf_file(pkg)) == 1


# ------------------------------------------------------------ fuzzing: only CtcError, ever

TWO_LINK_TEXT = two_link_urdf_path().read_text()
FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def only_ctc_errors(text: str, path: Path) -> None:
    path.write_text(text, encoding="utf-8")
    for call in (validate_urdf_file, load_robot):
        try:
            call(path)
        except CtcError:
            pass


def _drop(indices: list[int]) -> str:
    root = etree.fromstring(TWO_LINK_TEXT.encode())
    elements = [el for el in root.iter() if el is not root and isinstance(el.tag, str)]
    for k in sorted(set(indices), reverse=True):
        el = elements[k % len(elements)]
        if el.getparent() is not None:
            el.getparent().remove(el)
    return etree.tostring(root, encoding="unicode")


@FUZZ
@given(st.lists(st.integers(min_value=0, max_value=10_000), min_size=1, max_size=4))
def test_fuzz_dropped_elements(tmp_path, indices):
    """Dropping random elements never raises anything but a CtcError."""
    only_ctc_errors(_drop(indices), tmp_path / "fuzz.urdf")


NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["-1", "0", "1e308", "-1e308", "1e-320", "nan", "inf", "abc", "", " ", "1 2"]),
)
INERTIAL_ATTRS = [("mass", "value"), *[("inertia", k) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")]]


@FUZZ
@given(st.lists(st.tuples(st.sampled_from([0, 1]), st.sampled_from(INERTIAL_ATTRS), NUMBERS), min_size=1, max_size=5))
def test_fuzz_inertial_numbers(tmp_path, edits):
    """Random numbers (negative, NaN, inf, huge, garbage) in <inertial> never raise anything but a CtcError."""
    root = etree.fromstring(TWO_LINK_TEXT.encode())
    inertials = root.findall("link/inertial")
    for which, (tag, attr), value in edits:
        inertials[which].find(tag).set(attr, value)
    only_ctc_errors(etree.tostring(root, encoding="unicode"), tmp_path / "fuzz.urdf")


@FUZZ
@given(st.integers(min_value=0, max_value=len(TWO_LINK_TEXT)))
def test_fuzz_truncated(tmp_path, offset):
    """A file cut at any offset never raises anything but a CtcError."""
    only_ctc_errors(TWO_LINK_TEXT[:offset], tmp_path / "fuzz.urdf")


def test_fuzz_would_see_an_escape(tmp_path, monkeypatch):
    """The fuzz helper fails when something other than a CtcError escapes (it can fail)."""

    def boom(path, **kwargs):
        raise KeyError("escaped")

    monkeypatch.setitem(globals(), "validate_urdf_file", boom)
    with pytest.raises(KeyError):
        only_ctc_errors(TWO_LINK_TEXT, tmp_path / "x.urdf")


def test_huge_values_are_refused_not_overflowed():
    """A mass of 1e308 kg at 100 m overflows M(q) (m d² = 1e312): refused, with no RuntimeWarning."""
    err = refused(arm(mass="1e308", inertia=(1e307, 0, 0, 1e307, 0, 1e306), com="0 0 -100"))
    assert "too large" in str(err) or "overflow" in str(err)


# ------------------------------------------------------------ limits


@pytest.mark.parametrize(
    ("old", "new", "needles"),
    [
        ('effort="10"', 'effort="-10"', ["'j1' <limit> effort must be ≥ 0", "-10.0"]),
        ('velocity="5"', 'velocity="-5"', ["'j1' <limit> velocity must be ≥ 0"]),
        ('upper="3"', 'upper="1e300"', ["'j1' <limit> upper 1e+300 is beyond ±1e+06"]),
        ('lower="-3"', 'lower="-1e300"', ["'j1' <limit> lower -1e+300 is beyond ±1e+06"]),
        ('velocity="5"', 'velocity="1e-300"', ["'j1' <limit> velocity 1e-300 is below 1e-06"]),
    ],
)
def test_negative_and_extreme_limits_name_the_joint(old, new, needles):
    """Negative efforts and speeds (Pinocchio: 'min_effort greater than max_effort'), ±1e300, 1e-300: named."""
    err = refused(arm().replace(old, new, 1))
    assert all(n in str(err) for n in needles) and err.joint == "j1"


def test_a_limit_needs_effort_and_velocity_on_any_joint():
    """A continuous joint's <limit effort> without velocity is refused by name (urdfdom refuses the file)."""
    text = robot(
        link("base", inertial=False),
        link("l1"),
        joint("j1", "base", "l1", kind="continuous", limit='<limit effort="1"/>'),
    )
    assert "joint 'j1' <limit> velocity: missing" in str(refused(text))


def test_a_tiny_placeholder_mass_gets_the_true_reason():
    """A 1e-12 kg link with a tiny inertia: 'numerically singular', its mass and share of M(q) given."""
    err = refused(arm(mass="1e-12", inertia=(1e-13, 0, 0, 1e-13, 0, 1e-14)))
    assert err.joint == "j2" and "1e-12 kg in all" in str(err) and "numerically singular" in str(err)
    assert "no inertia about its axis" not in str(err)


def test_dynamics_numbers_are_checked():
    """<dynamics damping> must be a number ≥ 0, named by joint."""
    err = refused(arm().replace("</joint>", '<dynamics damping="-0.1"/></joint>', 1))
    assert err.joint == "j1" and "damping must be ≥ 0" in str(err)
