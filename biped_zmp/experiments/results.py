"""The typed results of the paper's experiments (Caballero et al. 2004, secs. 8-10), from the
run to the report: what a run measures (:class:`EventMetrics`, :class:`LoopMetrics`,
:class:`CaseMetrics`, :class:`ExperimentSummary`) and what a claim concludes (:class:`Claim`).

They become plain dicts only at the JSON boundary: :func:`to_json` writes, :func:`from_json`
reads, and ``metrics.json`` carries :data:`SCHEMA_VERSION`.  A printed number is a
:class:`Value`'s field rendered by :meth:`Value.text`, never parsed back out of text.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from dataclasses import dataclass, field
from functools import cache

from biped_zmp.util.jsonio import to_jsonable

__all__ = [
    "SCHEMA_VERSION",
    "VERDICTS",
    "EVIDENCE_STATUSES",
    "Value",
    "seconds",
    "zmp_value",
    "Evidence",
    "Bound",
    "Claim",
    "EventMetrics",
    "SlidingStats",
    "SlidingMetrics",
    "TrackingStats",
    "TrunkSetPoint",
    "LimitsHit",
    "SwitchEvent",
    "SetPointJump",
    "SetPointJumps",
    "LoopMetrics",
    "AmplitudeRule",
    "CaseMetrics",
    "RunInfo",
    "ExperimentSummary",
    "format_value",
    "to_json",
    "from_json",
    "claims_from_json",
    "experiments_from_json",
]

#: Version of the layout of ``metrics.json``'s experiments and claims (2: typed claims with
#: values, evidence rows, figure ids and a computed reason).
SCHEMA_VERSION = 2

#: The verdicts a claim can have: the paper's number is met, missed, or beyond any plant
#: consistent with eq. 9 and eq. 10 (the bound is the claim's :class:`Bound`), or the run
#: never showed what the claim is about (a claim on switching judged on a run with no
#: switch: ``untested``, with the reason in its ``fail_text``).
VERDICTS = ("pass", "fail", "infeasible", "untested")
#: What one evidence row of a claim is (:class:`Evidence`): judged (``meets``, ``misses``)
#: or not (``untested``, ``infeasible``, ``reported``).
EVIDENCE_STATUSES = ("meets", "misses", "untested", "infeasible", "reported")
#: What a claim judges: ``paper`` a claim the paper makes of its own loop; ``project`` a
#: feature this project adds where the paper prints nothing (its bumpless transfer, the
#: re-planning loop on one foot), judged by the same rules but not a reproduction.
SUBJECTS = ("paper", "project")


# ------------------------------------------------------------------------------------------
# Printed values.
# ------------------------------------------------------------------------------------------
def format_value(
    value,
    unit: str = "",
    digits: int = 3,
    *,
    decimals: int | None = None,
    signed: bool = False,
    none_text: str = "n/a",
) -> str:
    """``value`` with ``digits`` significant digits (or ``decimals`` fixed decimals) and its
    unit: ``2.75 s``, ``0.0170``, ``+0.0025``; None (not reached) as ``none_text``."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return none_text
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int) and decimals is None:
        text = f"{value:+d}" if signed else str(value)
    elif isinstance(value, float) and math.isinf(value):
        text = "\u221e" if value > 0 else "-\u221e"
    elif decimals is not None:
        text = f"{value:{'+' if signed else ''}.{decimals}f}"
    elif value == 0:
        text = "0"
    else:
        text = f"{value:{'+' if signed else ''}#.{digits}g}"
        mant, _, exp = text.partition("e")
        mant = mant.rstrip(".")
        text = f"{mant}e{int(exp)}" if exp else mant
    if not unit or unit == "-":
        return text
    if unit == "%":
        return f"{text}\u00a0%"
    return f"{text} {unit}"


@dataclass(frozen=True)
class Value:
    """One named measured value with its unit and the digits it is printed to.

    ``step`` (rounding to a multiple of it, ``rounding`` ``nearest``, ``down`` for an "at
    least" or ``up`` for a "below" statement) wins over ``decimals`` (fixed decimals), which
    wins over ``digits`` (significant digits): the printed resolution is chosen coarser than
    the spread a roundoff ensemble measured for the value (``docs/experiments.md``), so the
    printed digits do not depend on the CPU.  A percentage is stored as a fraction with unit
    ``%`` (``step`` then in percent)."""

    name: str
    value: float | int | bool | None
    unit: str = ""
    digits: int = 3
    decimals: int | None = None
    signed: bool = False
    none_text: str = "not reached"
    step: float | None = None
    rounding: str = "nearest"

    def number(self) -> str:
        """The value as printed, with its unit."""
        v = self.value
        if self.unit == "%" and isinstance(v, (int, float)) and not isinstance(v, bool):
            v = 100.0 * v
        decimals = self.decimals
        if (
            self.step
            and isinstance(v, (int, float))
            and not isinstance(v, bool)
            and math.isfinite(v)
        ):
            q = {"down": math.floor, "up": math.ceil}.get(self.rounding, round)(v / self.step)
            v = q * self.step
            decimals = max(0, -math.floor(math.log10(self.step) + 1e-9))
        return format_value(
            v,
            self.unit,
            self.digits,
            decimals=decimals,
            signed=self.signed,
            none_text=self.none_text,
        )

    def text(self) -> str:
        """``name number``: ``settling into +-0.0029 2.75 s``."""
        return f"{self.name} {self.number()}" if self.name else self.number()


def seconds(name: str, value, none_text: str = "not settled") -> Value:
    """A settling time as claims print it: to 0.1 s (a roundoff ensemble moves settling times
    by up to a few hundredths of a second)."""
    return Value(name, value, "s", decimals=1, none_text=none_text)


def zmp_value(name: str, value, signed: bool = False, digits: int = 2) -> Value:
    """A ZMP margin, peak or mean as claims print it: two significant digits.  A roundoff
    ensemble moves most of them by 0.1-0.7 %, within a unit of the second digit down to the
    smallest (0.0166); averaging the ZMP over 5-50 ms before taking the margin leaves the
    spreads as they are (the logged ZMP holds no relay chatter to remove).  Where a claim's
    margins move by more (the in-reach E5 amplitude, 3 %), the claim asks for ``digits=1``
    and prints its ratios beside (``docs/experiments.md``)."""
    return Value(name, value, "", digits=digits, signed=signed)


@dataclass(frozen=True)
class Evidence:
    """One per-case (per-event, per-joint) row of a claim: its values, whether the row meets
    the claim's criterion (None: not judged) and, for a row that misses, why, as a
    comparison of its own value against the criterion's limit (``3.09 s > 3 s``).

    ``status`` (:data:`EVIDENCE_STATUSES`) says what the row is: ``meets`` / ``misses`` for
    a judged row (set from ``ok``); for a row not judged, ``untested`` (the run did not show
    what the criterion is about, or the actuators did not do what the claim assumes),
    ``infeasible`` (no plant or actuator could meet it) or ``reported`` (shown beside the
    judged rows, the default)."""

    case: str
    item: str = ""  # the event ("placed"), the joint ("ankle") or "" for the whole case
    values: tuple[Value, ...] = ()
    ok: bool | None = None
    why: str = ""
    status: str = ""  # one of EVIDENCE_STATUSES; "" takes it from ``ok`` (None: "reported")

    def __post_init__(self):
        judged = {True: "meets", False: "misses"}.get(self.ok)
        allowed = (judged,) if judged else EVIDENCE_STATUSES[2:]
        status = self.status or (judged or "reported")
        if status not in allowed:
            raise ValueError(
                f"evidence {self.label!r}: status {self.status!r} with ok = {self.ok} is "
                f"outside the allowed range {allowed}"
            )
        object.__setattr__(self, "status", status)  # frozen: set once, here

    @property
    def label(self) -> str:
        return f"{self.case} {self.item}".strip()

    def text(self) -> str:
        return f"{self.label}: " + ", ".join(v.text() for v in self.values)


@dataclass(frozen=True)
class Bound:
    """A feasibility bound: the ZMP correction (or other quantity) the paper's number needs
    against the most any plant inside eq. 10's set (or the actuator) could give."""

    quantity: str  # what is bounded, e.g. "ZMP correction at 0.25 Hz"
    needed: float
    available: float
    unit: str = ""  # "" for the normalised ZMP
    source: str = ""  # how ``available`` was computed

    @property
    def exceeded(self) -> bool:
        return abs(self.needed) > self.available

    def text(self) -> str:
        # One significant digit where the printed sides keep the inequality; more where one
        # digit would print them alike or reversed (127 needed against 210 available: "200"
        # and "200"; 0.0486 against 0.0457: "0.04" and "0.05").
        for digits in (1, 2, 3):
            if self.exceeded:
                need_x = _rounded_number(0.95 * abs(self.needed), math.floor, digits)
                have_x = _rounded_number(self.available, math.ceil, digits)
                head = "needs more than {}, at most {} available"
                separated = need_x > have_x
            else:
                need_x = _rounded_number(abs(self.needed), math.ceil, digits)
                have_x = _rounded_number(self.available, math.floor, digits)
                head = "needs at most {}, more than {} available"
                separated = need_x < have_x
            need = _rounded(need_x, self.unit, round, digits)
            have = _rounded(have_x, self.unit, round, digits)
            head = head.format(need, have)
            if separated:
                break
        return f"{self.quantity}: {head}" + (f" ({self.source})" if self.source else "")


def _rounded_number(x: float, rnd, digits: int) -> float:
    """``x`` rounded by ``rnd`` to ``digits`` significant digits (non-positive or infinite
    values as they are)."""
    if x <= 0 or not math.isfinite(x):
        return x
    scale = 10.0 ** (math.floor(math.log10(x)) - (digits - 1))
    return rnd(x / scale) * scale


def _rounded(x: float, unit: str, rnd, digits: int = 1) -> str:
    """``x`` rounded to ``digits`` significant digits in the direction that keeps the bound's
    inequality true (``rnd``: floor for what is needed, ceil for what is available).  The
    needed side comes from the run's margins, which roundoff moves by about 0.3 %: it is
    floored from 0.95 x its value, so that a need just at a digit (E4: 0.0700) does not print
    0.07 on one CPU and 0.06 on another."""
    if x <= 0 or not math.isfinite(x):
        return format_value(x, unit)
    scale = 10.0 ** (math.floor(math.log10(x)) - (digits - 1))
    decimals = max(0, -int(math.floor(math.log10(scale))))
    return format_value(float(_rounded_number(x, rnd, digits)), unit, decimals=decimals)


_CONTINUES = ("of", "to")
#: At most this many failing evidence rows in a reason (the rest are counted).
_REASON_ROWS = 4


@dataclass
class Claim:
    """A claim of the paper judged on the model's runs.

    ``claim`` is what the model checks; ``paper_words`` the paper's quoted words with their
    section; ``paper_value`` the paper's number in short; ``values`` the headline measured
    values; ``evidence`` the per-case rows; ``figures`` the figure ids (``fig21``);
    ``verdict`` one of :data:`VERDICTS`; ``bound`` the feasibility bound where one was
    computed; ``notes`` the physical explanations.  :attr:`reason` is computed from the fields.
    """

    id: str
    claim: str
    paper_words: str
    paper_value: str
    reading: str
    values: tuple[Value, ...]
    evidence: tuple[Evidence, ...]
    verdict: str
    experiment: str = ""
    figures: tuple[str, ...] = ()
    bound: Bound | None = None
    notes: tuple[str, ...] = ()
    cases: tuple[str, ...] = ()
    rescaled: str = ""  # non-empty: how this variant departs from the paper's scenario
    fail_text: str = ""  # why it fails when no evidence row says so (a whole-run criterion)
    subject: str = "paper"  # one of SUBJECTS

    def __post_init__(self):
        if isinstance(self.verdict, bool):
            self.verdict = "pass" if self.verdict else "fail"
        if self.verdict not in VERDICTS:
            raise ValueError(
                f"claim {self.id}: verdict {self.verdict!r} is outside the allowed range {VERDICTS}"
            )
        if self.subject not in SUBJECTS:
            raise ValueError(
                f"claim {self.id}: subject {self.subject!r} is outside the allowed range {SUBJECTS}"
            )

    @property
    def failing(self) -> tuple[Evidence, ...]:
        return tuple(e for e in self.evidence if e.ok is False)

    @property
    def reason(self) -> str:
        """Empty for a pass; else ``fails: 1 kg rear, placed: 3.09 s > 3 s`` (the failing
        evidence rows), ``infeasible: <the bound>`` or ``untested: <why>``."""
        if self.verdict == "pass":
            return ""
        if self.verdict == "infeasible" and self.bound is not None:
            return "infeasible: " + self.bound.text()
        if self.verdict == "untested":
            return "untested: " + (self.fail_text or "the run did not show what the claim is about")
        rows = [f"{e.label}: {e.why}" if e.why else e.text() for e in self.failing]
        if len(rows) > _REASON_ROWS:
            rows = rows[: _REASON_ROWS - 1] + [f"and {len(rows) - _REASON_ROWS + 1} more rows"]
        if self.fail_text:
            rows.append(self.fail_text)
        head = "fails" if self.verdict == "fail" else self.verdict
        return f"{head}: " + ("; ".join(rows) or "no evaluated case")

    @property
    def summary(self) -> str:
        """The headline values, ``; ``-joined; a value named ``of`` or ``to`` continues the
        one before it (``events settled 13 of 14``, ``at the rail 79 % to 89 %``)."""
        out = ""
        for v in self.values:
            if out and v.name in _CONTINUES:
                out += " " + v.text()
            else:
                out += ("; " if out else "") + v.text()
        return out

    def value(self, name: str) -> Value:
        """The headline value called ``name``."""
        for v in self.values:
            if v.name == name:
                return v
        raise KeyError(
            f"claim {self.id} has no value {name!r}: allowed {[v.name for v in self.values]}"
        )


# ------------------------------------------------------------------------------------------
# What a run measures.
# ------------------------------------------------------------------------------------------
@dataclass
class EventMetrics:
    """One disturbance event of a run.  ``periodic`` events (sinusoids) have no settling
    time; a step's ``settling_time_s`` is into ``band`` about the reference, on the ZMP
    averaged over ``settling_average_s`` (metrics.settling_time), None if never settled."""

    time_s: float = 0.0
    kind: str = ""
    label: str = ""
    window_s: tuple[float, float] = (0.0, 0.0)
    periodic: bool = False
    band: float | None = None
    settling_average_s: float = 0.0
    open_loop_step: float | None = None
    pre_event_level: float | None = None
    settling_time_s: float | None = None
    settled_from_s: float | None = (
        None  # the event's own start of the steady part (a placed mass fully down)
    )
    settling_from_down_s: float | None = None
    peak_excursion: float | None = None
    peak_time_s: float | None = None
    final_deviation: float | None = None


@dataclass
class SlidingStats:
    fraction_outside: float = 0.0
    exits: int = 0
    longest_exit_s: float = 0.0
    max_abs_phi: float = 0.0
    fraction_at_voltage_limit: float | None = None


@dataclass
class SlidingMetrics:
    s_a: tuple[float, ...] = ()
    ankle: SlidingStats = field(default_factory=SlidingStats)
    trunk: SlidingStats = field(default_factory=SlidingStats)

    def joints(self) -> dict:
        return {"ankle": self.ankle, "trunk": self.trunk}


@dataclass
class TrackingStats:
    rms_motor_rad: float = 0.0
    max_abs_motor_rad: float = 0.0


@dataclass
class TrunkSetPoint:
    min_motor_rad: float = 0.0
    max_motor_rad: float = 0.0
    limits_motor_rad: tuple[float, float] = (-math.inf, math.inf)
    time_at_limit_s: float = 0.0
    max_abs_speed_motor_rad_per_s: float = 0.0


@dataclass
class LimitsHit:
    """The fraction of the analysed samples at each limit, and tipping."""

    travel_fraction: float = 0.0  # trunk position set point within 1 motor rad of its travel limit
    speed_fraction: float = 0.0  # trunk speed set point at >= 99 % of its limit
    speed_limit_motor_rad_per_s: float | None = None
    ankle_voltage_fraction: float = 0.0  # amplifier command at the rail
    trunk_voltage_fraction: float = 0.0
    voltage_limit_V: float | None = None
    tipped: bool = False  # the true ZMP reached a foot edge
    time_outside_support_s: float = 0.0

    def named(self) -> list[str]:
        """The limits hit, in words: ``trunk travel 38.2 % of the time``."""
        out = []
        for name, f in (
            ("trunk travel limit", self.travel_fraction),
            ("trunk speed limit", self.speed_fraction),
            ("ankle amplifier at its voltage limit", self.ankle_voltage_fraction),
            ("trunk amplifier at its voltage limit", self.trunk_voltage_fraction),
        ):
            if f > 0:
                out.append(f"{name} {100 * f:.1f} % of the time")
        if self.tipped:
            out.append(f"tipped (ZMP at a foot edge {self.time_outside_support_s:.2f} s)")
        return out


@dataclass
class SwitchEvent:
    time_s: float = 0.0
    index: int = 0
    from_: int = 0
    to: int = 0


@dataclass
class SetPointJump:
    time_s: float = 0.0
    step: float = 0.0
    typical: float = 0.0
    ratio: float = 0.0
    at_speed_limit: bool = False


@dataclass
class SetPointJumps:
    position: tuple[SetPointJump, ...] = ()
    speed: tuple[SetPointJump, ...] = ()


@dataclass
class LoopMetrics:
    """What one run (a case in one loop) measures."""

    zmp_reference: float = 0.0
    analysis_window_s: tuple[float, float] = (0.0, 0.0)
    margin: float = 0.0
    rms: float = 0.0
    mean_deviation: float = 0.0
    amplitude: float = 0.0
    margin_true_zmp: float = 0.0
    time_outside_support_s: float = 0.0
    time_contact_lost_s: float = 0.0
    events: tuple[EventMetrics, ...] = ()
    tracking: dict[str, TrackingStats] = field(default_factory=dict)
    sliding: SlidingMetrics = field(default_factory=SlidingMetrics)
    trunk_set_point: TrunkSetPoint = field(default_factory=TrunkSetPoint)
    limits: LimitsHit = field(default_factory=LimitsHit)
    switching: tuple[SwitchEvent, ...] = ()
    set_point_jumps: SetPointJumps = field(default_factory=SetPointJumps)
    wall_s: float = 0.0
    cached: bool = False

    @property
    def steps(self) -> tuple[EventMetrics, ...]:
        return tuple(e for e in self.events if not e.periodic)

    @property
    def periodic(self) -> bool:
        return any(e.periodic for e in self.events)


@dataclass
class AmplitudeRule:
    """How a rule-scaled case got its amplitude, and how far it missed its target (a clipped
    amplitude gives less than the target)."""

    probe_amplitude: float = 0.0
    measure: str = ""
    target_setting: float = 0.0
    relative_to: str = ""
    target: float = 0.0
    probe_value: float = 0.0
    factor: float = 0.0
    from_case: str | None = None
    clipped: bool = False
    wanted_amplitude: float | None = None
    achieved: float | None = None  # the measure on the scaled run itself
    scaled_foot_loads: bool = False  # the masses on the foot scaled by the factor too

    @property
    def miss_fraction(self) -> float | None:
        """``achieved / target - 1`` (negative: short of the target)."""
        if self.achieved is None or not self.target:
            return None
        return self.achieved / self.target - 1.0


@dataclass
class CaseMetrics:
    description: str = ""
    loops: dict[str, LoopMetrics] = field(default_factory=dict)
    amplitude_rule: AmplitudeRule | None = None
    applied: str = ""  # the disturbances the run applied, computed from its configuration

    @property
    def closed(self) -> LoopMetrics:
        return self.loops["closed"]

    @property
    def open(self) -> LoopMetrics | None:
        return self.loops.get("open")


@dataclass
class RunInfo:
    wall_s: float = 0.0
    cached: bool = False
    key: str | None = None


@dataclass
class ExperimentSummary:
    """One experiment's entry in ``metrics.json``."""

    name: str = ""
    experiment: str = ""
    paper_figure: str | int | None = None
    title: str = ""
    description: str = ""
    claims: tuple[Claim, ...] = ()
    cases: dict[str, CaseMetrics] = field(default_factory=dict)
    runs: dict[str, RunInfo] = field(default_factory=dict)
    wall_s: float = 0.0
    backend: str = ""
    figures: tuple[str, ...] = ()
    schema_version: int = SCHEMA_VERSION


# ------------------------------------------------------------------------------------------
# The JSON boundary.
# ------------------------------------------------------------------------------------------
def _key(name: str) -> str:
    return name[:-1] if name.endswith("_") else name  # ``from_`` is ``from`` in JSON


def to_json(obj):
    """Plain JSON types of a result (dataclasses to dicts; a :class:`Claim` also gets its
    computed ``reason`` and ``summary`` for readers of the file)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out = {_key(f.name): to_json(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
        if isinstance(obj, Claim):
            out["reason"] = obj.reason
            out["summary"] = obj.summary
        return out
    if isinstance(obj, dict):
        return {str(k): to_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_json(v) for v in obj]
    return to_jsonable(obj)


@cache
def _hints(cls) -> dict:
    return typing.get_type_hints(cls)


def _number(x):
    if x == "inf":
        return math.inf
    if x == "-inf":
        return -math.inf
    return x


def _build(tp, data):
    """``data`` (JSON) as type ``tp``; missing fields take their defaults."""
    if data is None:
        return None
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in args if a is not type(None)]
        for a in inner:
            if dataclasses.is_dataclass(a) and isinstance(data, dict):
                return _build(a, data)
        if float in inner or int in inner:
            return _number(data)
        return data
    if dataclasses.is_dataclass(tp):
        if not isinstance(data, dict):
            raise ValueError(f"{tp.__name__}: expected a JSON object, got {type(data).__name__}")
        hints = _hints(tp)
        kwargs = {}
        for f in dataclasses.fields(tp):
            k = _key(f.name)
            if k in data:
                kwargs[f.name] = _build(hints[f.name], data[k])
        return tp(**kwargs)
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_build(args[0], v) for v in data)
        return tuple(_build(a, v) for a, v in zip(args, data))
    if origin is list:
        return [_build(args[0], v) for v in data]
    if origin is dict:
        return {k: _build(args[1], v) for k, v in data.items()}
    if tp is float:
        return _number(data)
    return data


def from_json(cls, data):
    """The result of type ``cls`` from its JSON dict (:func:`to_json`'s output)."""
    return _build(cls, data)


def claims_from_json(items) -> list[Claim]:
    """Claims from a JSON list (dicts) or already typed; a claim of an older schema (no
    ``values``) is refused with its id."""
    out = []
    for c in items or []:
        if isinstance(c, Claim):
            out.append(c)
            continue
        if "values" not in c:
            raise ValueError(
                f"claim {c.get('id')!r}: written by an older metrics.json layout (no typed "
                f"values); allowed: schema_version {SCHEMA_VERSION} (rerun reproduce)"
            )
        out.append(from_json(Claim, c))
    return out


def experiments_from_json(entries) -> dict[str, ExperimentSummary]:
    """``metrics.json``'s ``experiments`` mapping as typed summaries."""
    return {
        name: e if isinstance(e, ExperimentSummary) else from_json(ExperimentSummary, e)
        for name, e in (entries or {}).items()
    }
