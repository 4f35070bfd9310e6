"""Every registered method is one Identifier: ``identify_<method>(log, options)`` returning a frozen result."""

import dataclasses
import inspect
import pickle
import typing

import pytest

from workbench import identification
from workbench.data.records import Log
from workbench.experiments import excitation
from workbench.experiments import manoeuvres as mn
from workbench.identification import IdentifyOptions
from workbench.identification.base import Identifier
from workbench.identification.result import IdentificationResult
from workbench.ship.vessels import PATROL
from workbench.simulation import run as simulation
from workbench.ship.fleet import vessel_named

#: Methods whose log is a manoeuvre of their own kind; the others get a closed-loop multisine.
ZIGZAG_ONLY = {"kempf"}


@pytest.fixture(scope="module")
def logs():
    _, multisine = simulation.run(PATROL, excitation.default_excitation(PATROL), 120.0, dt=0.02)
    traj, _ = mn.run_manoeuvre("zigzag10", PATROL, vessel_named("patrol").particulars, None, dt=0.02, duration_s=80.0)
    return {"multisine": multisine, "zigzag": Log(traj.t, traj.psi, traj.delta)}


def test_every_registered_method_has_the_identifier_signature():
    wanted = typing.get_type_hints(Identifier.__call__)
    for name in identification.methods():
        fn = identification.get(name)
        assert fn.__name__ == "identify_" + name.replace("-", "_"), name
        params = list(inspect.signature(fn).parameters)
        assert params == ["log", "options"], (name, params)
        assert typing.get_type_hints(fn) == wanted, name


@pytest.mark.slow
@pytest.mark.parametrize("name", list(identification.methods()))
def test_every_registered_method_returns_a_frozen_result(name, logs):
    log = logs["zigzag" if name in ZIGZAG_ONLY else "multisine"]
    res = identification.identify(log, name, IdentifyOptions(abc=False))
    assert isinstance(res, IdentificationResult)
    # the patrol boat's K: a check that a model came back, not of each method's accuracy (their own tests)
    assert res.K == pytest.approx(PATROL.K, rel=0.1), name
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.warnings = ()
    with pytest.raises(TypeError, match="frozen"):
        res.metrics["heading_fit_percent"] = 100.0
    with pytest.raises(TypeError, match="frozen"):
        res.settings.update(anything=1)
    assert isinstance(res.warnings, tuple)
    # the result still travels (the batch sends results between processes) and equals itself there
    assert pickle.loads(pickle.dumps(res)).to_dict() == res.to_dict()
