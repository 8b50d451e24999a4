"""The generated scenario reference is current, lists every field, and each numeric range
it prints is the one ``validate`` enforces (probed just inside and just outside each bound)."""

import copy
import dataclasses
import math
import typing
from pathlib import Path

import pytest

from biped_zmp.experiments.scenario_schema import (
    AmplitudeRuleSpec,
    AnkleSinusoidSpec,
    DisturbanceSpec,
    Scenario,
    ScenarioSet,
)
from biped_zmp.model.disturbances import FootLoad, PlatformProfile, PlatformSinusoid, PlatformStep
from biped_zmp.report.scenario_reference import (
    FIELDS,
    SCHEMA_CLASSES,
    Range,
    scenario_reference_markdown,
)

DOC = Path(__file__).resolve().parents[1] / "docs" / "scenario_reference.md"


def test_the_reference_in_docs_is_current():
    assert DOC.read_text() == scenario_reference_markdown(), (
        "regenerate: python -m biped_zmp.report.scenario_reference > docs/scenario_reference.md"
    )


def _reachable(cls, seen):
    """Every dataclass a YAML file can reach from ``cls``."""
    if cls in seen:
        return
    seen.append(cls)
    for f in dataclasses.fields(cls):
        if not f.metadata.get("yaml", True):
            continue
        stack = [typing.get_type_hints(cls)[f.name]]
        while stack:
            tp = stack.pop()
            if dataclasses.is_dataclass(tp):
                _reachable(tp, seen)
            stack += list(typing.get_args(tp))


def test_every_field_of_the_schema_is_documented_once():
    seen = []
    _reachable(ScenarioSet, seen)
    assert set(seen) == set(SCHEMA_CLASSES)
    fields = {
        f"{c.__name__}.{f.name}"
        for c in SCHEMA_CLASSES
        for f in dataclasses.fields(c)
        if f.metadata.get("yaml", True)
    }
    assert set(FIELDS) == fields


def _scenario() -> Scenario:
    """One case holding one of each schema object, every field at its default."""
    return Scenario(
        name="probe",
        duration_s=5.0,
        disturbances=DisturbanceSpec(
            platform_steps=[PlatformStep()],
            platform_sinusoids=[PlatformSinusoid()],
            platform_profiles=[PlatformProfile()],
            foot_loads=[FootLoad()],
            ankle_sinusoid=AnkleSinusoidSpec(),
        ),
        amplitude_rule=AmplitudeRuleSpec(),
    )


def _owner(scenario: Scenario, cls):
    if cls is Scenario:
        return scenario
    d = scenario.disturbances
    objects = [
        d,
        scenario.metrics,
        scenario.amplitude_rule,
        d.ankle_sinusoid,
        d.platform_steps[0],
        d.platform_sinusoids[0],
        d.platform_profiles[0],
        d.foot_loads[0],
    ]
    return next(o for o in objects if type(o) is cls)


_PROBES = []
for key, (_, allowed) in FIELDS.items():
    if not isinstance(allowed, Range) or key.startswith("ScenarioSet."):
        continue
    for bound, open_, side in ((allowed.lo, allowed.lo_open, -1), (allowed.hi, allowed.hi_open, 1)):
        if math.isfinite(bound):
            step = 1e-6 * max(1.0, abs(bound))
            inside = bound - side * step if open_ else bound
            outside = bound if open_ else bound + side * step
            _PROBES.append(pytest.param(key, inside, outside, id=f"{key}{'<>'[side > 0]}"))


@pytest.mark.parametrize("key, inside, outside", _PROBES)
def test_each_printed_bound_is_the_one_validate_enforces(key, inside, outside):
    cls_name, name = key.split(".")
    cls = next(c for c in SCHEMA_CLASSES if c.__name__ == cls_name)
    assert _scenario().validate("s") is None
    for value, ok in ((inside, True), (outside, False)):
        scenario = copy.deepcopy(_scenario())
        owner = _owner(scenario, cls)
        object.__setattr__(owner, name, value)
        if cls_name == "AnkleSinusoidSpec" and name == "amplitude_motor_rad":
            scenario.disturbances.ankle_sinusoid = owner  # the end stops are tested apart
        if ok:
            try:
                scenario.validate("s")
            except ValueError as error:
                # Only a check of another, narrower rule may refuse the value just inside.
                assert f".{name} " not in str(error), error
        else:
            with pytest.raises(ValueError, match=rf"\.{name} = "):
                scenario.validate("s")
