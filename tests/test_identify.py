"""Friction identification: least squares on the simulated plant, checked on a fresh excitation."""

import numpy as np

from reactive_lang.cli.main import main
from reactive_lang.robot.friction import FrictionModel
from reactive_lang.robot.identify import fit_friction, friction_samples
from reactive_lang.runtime.identify import excite, identify
from reactive_lang.robot.model import RobotModel
from reactive_lang.sim.scenario import Scenario
from reactive_lang.sim.world import World


def test_identified_parameters_within_10_percent_of_the_plant():
    sc = Scenario(friction_scale=1.3)
    model = identify(sc, seconds=15.0, seed=0)
    plant = World(sc).model
    np.testing.assert_allclose(model.viscous, plant.dof_damping[:7], rtol=0.1)
    np.testing.assert_allclose(model.coulomb, plant.dof_frictionloss[:7], rtol=0.1)
    # on a fresh excitation (other seed) the identified model explains the friction torques,
    # and its band of eq. (28) brackets nearly all of them
    robot = RobotModel()
    fresh = excite(sc, robot, seconds=10.0, seed=7)
    tau_f = friction_samples(robot, fresh)
    refit = fit_friction(fresh.qd, tau_f)
    np.testing.assert_allclose(refit.viscous, model.viscous, rtol=0.1)
    np.testing.assert_allclose(refit.coulomb, model.coulomb, rtol=0.1)
    _, lo, hi = model.bounds(fresh.qd)
    inside = np.mean((tau_f >= lo) & (tau_f <= hi))
    assert inside > 0.99


def test_identify_command_writes_a_loadable_model(tmp_path, capsys):
    out = tmp_path / "friction.toml"
    assert main(["identify", "--out", str(out), "--seconds", "5"]) == 0
    model = FrictionModel.from_toml(out)
    assert np.all(model.viscous > 0) and np.all(model.coulomb > 0)
    prog = tmp_path / "p.rl"
    prog.write_text("MoveTo pose(0.40, 0.05, 0.35);\n")
    assert main(["run", str(prog), "--friction", str(out), "--no-camera", "--quiet",
                 "--summary", str(tmp_path / "s.json"), "--log", str(tmp_path / "l.npz")]) == 0


def test_bad_friction_file_is_a_clear_error(tmp_path):
    bad = tmp_path / "f.toml"
    bad.write_text("viscous = [1, 2]\n")
    try:
        FrictionModel.from_toml(bad)
    except ValueError as exc:
        assert "'viscous' must be 7 finite non-negative numbers" in str(exc)
    else:
        raise AssertionError("no error")
