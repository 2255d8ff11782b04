"""The public surface of 0.3.0: small at the top level, the jobs in their subpackages, and
gimbalpin 0.1's names gone (CHANGELOG.md, 0.3.0)."""

from __future__ import annotations

import importlib
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import gimbalpin as gp
from gimbalpin.state import State, StateBatch

ROOT = Path(__file__).resolve().parents[2]

#: gimbalpin 0.1's module paths (retired in 0.3.0) and where each concept lives now.
OLD_MODULES = {
    "batch": "gimbalpin.motion.batch", "check": "gimbalpin.routes.check",
    "composition": "gimbalpin.routes.composition", "config": "gimbalpin.model.config",
    "derivation": "gimbalpin.routes.derivation", "distributed": "gimbalpin.motion.distributed",
    "gimbal_attitude": "gimbalpin.flight.mavlink", "kinematics": "gimbalpin.motion.kinematics",
    "optics": "gimbalpin.motion.optics", "pipeline": "gimbalpin.motion.pipeline",
    "plots": "gimbalpin.flight.plots", "points": "gimbalpin.motion.points",
    "replay": "gimbalpin.flight.replay", "rig": "gimbalpin.model",
    "stabilizer": "gimbalpin.configuration", "urdf_tools": "gimbalpin.model.build",
    "urdfio": "gimbalpin.model.urdf_io",
}

#: names that left the top level in 0.3.0 -> the module that holds them.
JOBS = {
    "aim": "gimbalpin.sensor.aim", "AimResult": "gimbalpin.sensor.aim",
    "AIM_SINGULARITY_TOL": "gimbalpin.sensor.aim", "locate": "gimbalpin.sensor.locate",
    "flow_field": "gimbalpin.sensor.flow", "flow_parts": "gimbalpin.sensor.flow",
    "motion_blur": "gimbalpin.sensor.blur", "ground_depth": "gimbalpin.sensor.ground",
    "load_depth": "gimbalpin.sensor.depth_files", "track_flight": "gimbalpin.flight.track",
    "TrackResult": "gimbalpin.flight.track", "run_check": "gimbalpin.routes.check",
    "sample_scenarios": "gimbalpin.routes.check", "load_scenario": "gimbalpin.scenario",
}


def _fresh(code: str) -> str:
    return subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                          text=True).stdout


def test_import_gimbalpin_loads_no_job_subpackage():
    loaded = _fresh("import sys, gimbalpin\nprint(' '.join(sorted(sys.modules)))").split()
    for pkg in ("gimbalpin.sensor", "gimbalpin.flight", "gimbalpin.routes", "gimbalpin.viz",
                "gimbalpin.cli", "gimbalpin.bench", "meshcat", "yourdfpy", "matplotlib"):
        assert pkg not in loaded, f"import gimbalpin imports {pkg}"
    assert "gimbalpin.motion.engine" in loaded  # the check can fail: it sees what is loaded


def test_the_top_level_is_the_rig_states_motion_points_and_errors():
    assert len(gp.__all__) <= 40, len(gp.__all__)
    for name in gp.__all__:
        assert hasattr(gp, name), name
    for name, home in JOBS.items():
        assert name not in gp.__all__, name
        with pytest.raises(AttributeError):
            getattr(gp, name)
        assert hasattr(importlib.import_module(home), name), (name, home)
    errors = importlib.import_module("gimbalpin.errors")
    exported = {n for n in gp.__all__ if n.endswith(("Error", "Warning"))}
    # the errors of the rig, states and motion at the top; the jobs' own (aim, viewer, bench,
    # logs) stay in gimbalpin.errors, beside them
    assert exported <= set(errors.__all__), exported - set(errors.__all__)
    assert exported >= {"GimbalpinError", "GimbalpinWarning", "InvalidInputError",
                        "InputFileError", "JointLimitError", "SingularityError", "RigError",
                        "MissingDependencyError", "MissingNameError"}, exported
    assert not exported & {"AimError", "BenchError", "BrowserError", "ServerError"}, exported


def test_version_is_0_3_0_in_the_package_and_its_metadata():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert gp.__version__ == project["version"] == "0.3.0"
    assert "## 0.3.0" in (ROOT / "CHANGELOG.md").read_text()


@pytest.mark.parametrize("old", sorted(OLD_MODULES))
def test_the_0_1_module_paths_are_gone(old):
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module(f"gimbalpin.{old}")
    importlib.import_module(OLD_MODULES[old])  # the concept itself is where the table says
    with pytest.raises(AttributeError):
        getattr(gp, old)


@pytest.mark.parametrize("old", ["BatchResult", "ComposedMotion", "NoteGeometry",
                                 "composed_motion", "frame_twist", "derivation"])
def test_the_0_1_top_level_names_are_gone(old):
    with pytest.raises(AttributeError):
        getattr(gp, old)


def test_the_0_1_keyword_and_attribute_names_are_refused(rig, generic_state):
    for cls in (State, StateBatch):
        with pytest.raises(TypeError, match="alpha"):
            cls(np.zeros(3), np.eye(3), alpha=0.3)
    with pytest.raises(AttributeError):
        State(np.zeros(3), np.eye(3)).beta  # noqa: B018
    cam = gp.camera_motion(rig, generic_state).camera
    for name in ("twist_world", "twist_local_world_aligned"):
        with pytest.raises(AttributeError):
            getattr(cam, name)
    with pytest.raises(gp.InvalidInputError, match="reference"):
        cam.twist("local_world_aligned")
    with pytest.raises(gp.InvalidInputError, match="world_aligned.*spatial"):
        cam.twist("world")  # ambiguous: Pinocchio's WORLD or world-aligned
    assert cam.twist(pin.LOCAL_WORLD_ALIGNED) is cam.twist_world_aligned
    replay = importlib.import_module("gimbalpin.flight.replay")
    assert not hasattr(replay, "track") and hasattr(replay, "evaluate_series")
