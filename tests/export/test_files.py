"""The export folder: the issue's ABI in ctc_law.h, a CMake build, a README of law, units, order, provenance."""

from __future__ import annotations

import hashlib
import subprocess

import numpy as np
import pytest

from ctc.export import EXPORT_FILES, law_of_controller, law_of_run, write_export
from ctc.export.build import c_compiler
from ctc.regressor import inertial_parameters
from ctc.robot import two_link_urdf_path
from ctc.runs.run import build_run
from ctc.spec.run_spec import RunSpec

#: The ABI exactly as the issue writes it, as a C program that must compile against ctc_law.h with -Werror.
ABI_USE = """#include "ctc_law.h"
typedef int check_nq[CTC_LAW_NQ > 0 ? 1 : -1];
typedef int check_nv[CTC_LAW_NV > 0 ? 1 : -1];
size_t (*state_size)(void) = ctc_law_state_size;
void (*init)(ctc_law_state *s) = ctc_law_init;
int (*step)(ctc_law_state *s, double t, const double *q, const double *v, const double *q_des,
            const double *v_des, const double *a_des, double *tau) = ctc_law_step;
int (*torque)(const double *q, const double *v, const double *q_des, const double *v_des,
              const double *a_des, double *tau) = ctc_law_torque;
int main(void) { return (int)(state_size() == 0); }
"""


@pytest.fixture
def payload_export(tmp_path):
    """The export of a run with a payload and a model mismatch (the controller's model a copy of the URDF file)."""
    model_file = tmp_path / "identified.urdf"
    model_file.write_text(two_link_urdf_path().read_text())
    spec = RunSpec().with_values({
        "controller.kind": "adaptive", "controller.model": str(model_file), "simulation.control_period": 0.001,
        "plant.payload": [{"link": "link2", "mass": 0.5, "com": [0.0, 0.0, 0.2]}], "controller.delay_periods": 1,
    })  # fmt: skip
    run = build_run(spec)
    law = law_of_run(run, config="run.toml")
    write_export(law, tmp_path / "law")
    return law, tmp_path / "law", model_file


def test_the_header_holds_the_abi_of_the_issue(robots, tmp_path):
    """A program using the issue's declarations and macros compiles against ctc_law.h under -Werror, and runs."""
    from ctc.controller import make_controller
    from ctc.gains import Gains

    robot = robots["mixed"]
    write_export(law_of_controller(make_controller("ctc", robot, Gains.from_values(30.0, 11.0, robot.nv)), period=1e-3),
                 tmp_path)  # fmt: skip
    header = (tmp_path / "ctc_law.h").read_text()
    assert f"#define CTC_LAW_NQ {robot.nq} " in header and f"#define CTC_LAW_NV {robot.nv} " in header
    assert "typedef struct ctc_law_state ctc_law_state;" in header
    (tmp_path / "use.c").write_text(ABI_USE)
    exe = tmp_path / "use"
    subprocess.run([c_compiler(), "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I", str(tmp_path),
                    str(tmp_path / "use.c"), str(tmp_path / "ctc_law.c"), "-o", str(exe), "-lm"],
                   check=True)  # fmt: skip
    assert subprocess.run([str(exe)], check=False).returncode == 0


@pytest.mark.slow
def test_the_cmake_project_builds_the_static_library(payload_export, tmp_path):
    """CMakeLists.txt builds the static library ctc_law (C99, the strict warnings as errors)."""
    _, folder, _ = payload_export
    build = tmp_path / "build"
    subprocess.run(["cmake", "-S", str(folder), "-B", str(build)], check=True, capture_output=True)
    subprocess.run(["cmake", "--build", str(build)], check=True, capture_output=True)
    assert (build / "libctc_law.a").is_file()


def test_the_readme_states_law_units_order_and_provenance(payload_export):
    """README.md: the law and its gains, units, joint order, the model's URDF SHA-256, parameters and the payload."""
    law, folder, model_file = payload_export
    assert sorted(p.name for p in folder.iterdir()) == sorted(EXPORT_FILES)
    text = (folder / "README.md").read_text()
    assert "tau = Y(q, v, v_r, a_r) phi_hat" in text and "Gamma Y^T s" in text
    assert "- K_p [1/s^2] = diag(40.0, 40.0)" in text
    assert "| q[0], v[0] | joint1 | joint1 | rad, rad/s, rad/s^2, N m |" in text
    assert "| q[1], v[1] | joint2 | joint2 | rad, rad/s, rad/s^2, N m |" in text
    assert hashlib.sha256(model_file.read_bytes()).hexdigest() in text
    assert str(model_file.resolve()) in text
    phi = inertial_parameters(law.model)
    assert f"| m_link2 | {float(phi[10])!r} |" in text and f"| mz_link1 | {float(phi[3])!r} |" in text
    assert "'mass': 0.5" in text and "'link': 'link2'" in text
    assert "1 period(s) later" in text and "T = 0.001 s" in text
    for words in ("on_activate", "update(", "fixed-rate loop", "ctc_law_init", "CTC_LAW_PERIOD"):
        assert words in text


def test_the_readme_parameters_are_the_controller_models(payload_export):
    """The parameter table is the controller's model (not the plant's with its payload): m_link2 = the URDF's."""
    law, folder, _ = payload_export
    text = (folder / "README.md").read_text()
    m2 = float(text.split("| m_link2 | ")[1].split(" |")[0])
    assert m2 == pytest.approx(2.0458, abs=1e-12)  # Table 1's forearm, without the 0.5 kg payload
    assert np.isclose(law.adaptation.phi0[10], m2)


def test_the_readme_names_a_perturbed_plant():
    """A run whose plant was perturbed says so, with its percent and seed, and that the law keeps its model."""
    from ctc.export.readme import readme_text

    law = law_of_run(build_run(RunSpec().with_values({"plant.perturb": {"percent": 10.0, "seed": 3}})))
    text = readme_text(law)
    assert (
        "- the run's plant was perturbed: {'percent': 10.0, 'seed': 3} (the law keeps the controller's model)" in text
    )
