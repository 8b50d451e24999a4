"""A case's description computed from its own configuration: the masses, tilts, sinusoids
and amplitude rules it applies (Caballero et al. 2004, secs. 8-10), so that a title or a
listing never says another number than the run uses.  Light: it reads the plain dicts of a
scenario file (or :meth:`Scenario.to_dict`), with no model imported."""

from __future__ import annotations

__all__ = ["describe_disturbances", "describe_case"]

_RULE_WORDS = {
    "static_tilt_shift": "a static ZMP shift",
    "open_margin": "an open-loop ZMP margin",
    "open_mean": "an open-loop mean ZMP shift",
    "closed_margin": "a closed-loop ZMP margin",
}


def _rule_text(rule: dict) -> str:
    what = _RULE_WORDS.get(rule.get("measure"), str(rule.get("measure", "")).replace("_", " "))
    target = rule.get("target")
    if rule.get("from_case"):
        return f"amplitude by the rule of case {rule['from_case']}"
    rel = " x the trunk's static reach" if rule.get("relative_to") == "static_reach" else ""
    return f"amplitude set by rule for {what} of {target:g}{rel}"


def describe_disturbances(d: dict, rule: dict | None = None) -> str:
    """``platform tilt step of 0.0387 rad at 1 s over 0.2 s; 1 kg at -0.08 m from 3 s to 9
    s``; with an unresolved amplitude ``rule`` (a scenario file as written) the amplitudes are
    the probe's and the rule is named instead."""
    probe = " (probe)" if rule else ""
    parts = []
    for ld in d.get("foot_loads") or []:
        text = (
            f"{ld.get('mass_kg', 1.0):g} kg at {ld.get('position_m', 0.09):+.2f} m from "
            f"{ld.get('place_time_s', 1.0):g} s"
        )
        remove = ld.get("remove_time_s")
        if isinstance(remove, (int, float)) and remove != float("inf"):
            text += f" to {remove:g} s"
        if ld.get("placement_shape", "step") != "step":
            text += f" (set down over {ld.get('placement_s', 0):g} s, {ld['placement_shape']})"
        parts.append(text)
    for s in d.get("platform_steps") or []:
        parts.append(
            f"platform tilt step of {s['amplitude_rad']:+.4g} rad{probe} at {s.get('start_time_s', 0):g} s "
            f"over {s.get('rise_time_s', 0):g} s"
        )
    for s in d.get("platform_sinusoids") or []:
        parts.append(
            f"platform sinusoid of {s['amplitude_rad']:.4g} rad{probe} at {s['frequency_hz']:g} Hz "
            f"from {s.get('start_time_s', 0):g} s"
        )
    for s in d.get("platform_profiles") or []:
        parts.append(f"platform profile over {s['times_s'][0]:g}-{s['times_s'][-1]:g} s")
    a = d.get("ankle_sinusoid")
    if a:
        parts.append(
            f"ankle sinusoid of {a['amplitude_motor_rad']:.4g} motor rad{probe} at "
            f"{a['frequency_hz']:g} Hz from {a.get('start_time_s', 0):g} s"
        )
    text = "; ".join(parts) or "no disturbance"
    if rule:
        text += "; " + _rule_text(rule)
    return text


def describe_case(case) -> str:
    """:func:`describe_disturbances` of a :class:`~biped_zmp.experiments.scenarios.Scenario`
    (after its amplitude rule is applied: the amplitudes the run uses)."""
    d = case.to_dict()
    return describe_disturbances(d["disturbances"], d.get("amplitude_rule"))
