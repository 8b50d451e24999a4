"""The cascade's block diagram as SVG: Drake's ``GetGraphvizString`` laid out by Graphviz ``dot``.

Graphviz comes from Debian's ``graphviz`` package (``/usr/bin/dot``); :func:`ensure_graphviz`
installs it with ``apt-get`` when it is missing and we run as root (as CI does), and otherwise
raises :class:`GraphvizNotFound` with the command to run.

Examples
--------
>>> from biped_zmp.simulation.cascade import build_cascade_diagram   # doctest: +SKIP
>>> diagram_svg(build_cascade_diagram().diagram, "out/cascade.svg")   # doctest: +SKIP
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

__all__ = [
    "INSTALL_COMMAND",
    "GraphvizNotFound",
    "find_dot",
    "ensure_graphviz",
    "graphviz_to_svg",
    "hide_systems",
    "diagram_svg",
    "inline_svg",
    "describe_systems",
    "write_graphviz",
]

#: How to install Graphviz on Debian (what :func:`ensure_graphviz` runs as root).
INSTALL_COMMAND = "apt-get update && apt-get install -y graphviz"


class GraphvizNotFound(RuntimeError):
    """Graphviz's ``dot`` is not installed and could not be installed."""


def find_dot() -> str | None:
    """Path of Graphviz's ``dot``, or None."""
    return shutil.which("dot")


def ensure_graphviz(*, install: bool = True, verbose: bool = True) -> str:
    """Path of ``dot``, installing Debian's ``graphviz`` when missing and running as root.

    Raises
    ------
    GraphvizNotFound
        ``dot`` is missing and cannot be installed here (not root, no apt-get, ``install`` False
        or the installation failed); the message names the command to run.
    """
    dot = find_dot()
    if dot:
        return dot
    why = None
    if not install or os.environ.get("BIPED_ZMP_NO_INSTALL"):
        why = "automatic installation is off"
    elif shutil.which("apt-get") is None:
        why = "apt-get is not available"
    elif os.geteuid() != 0:
        why = "installing it needs root"
    if why is None:
        env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
        for cmd in (["apt-get", "update", "-q"], ["apt-get", "install", "-y", "-q", "graphviz"]):
            if verbose:
                print("biped-zmp: installing Graphviz:", " ".join(cmd), file=sys.stderr, flush=True)
            result = subprocess.run(
                cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
            )
            if result.returncode != 0:
                tail = "\n".join(result.stdout.splitlines()[-5:])
                why = f"`{' '.join(cmd)}` failed (exit {result.returncode}):\n{tail}"
                break
        dot = find_dot()
        if dot:
            return dot
        why = why or "apt-get finished but `dot` is still not on PATH"
    raise GraphvizNotFound(
        f"Graphviz's `dot` is not installed ({why}); install it with: "
        f"{'sudo ' if os.geteuid() != 0 else ''}{INSTALL_COMMAND}"
    )


def graphviz_to_svg(dot_source: str, *, dot: str | None = None, timeout_s: float = 60.0) -> str:
    """Lay out Graphviz source with ``dot -Tsvg``; return the SVG text."""
    dot = dot or ensure_graphviz()
    result = subprocess.run(
        [dot, "-Tsvg"], input=dot_source, capture_output=True, text=True, timeout=timeout_s
    )
    if result.returncode != 0:
        raise RuntimeError(f"dot -Tsvg failed (exit {result.returncode}): {result.stderr.strip()}")
    return result.stdout


_NODE = re.compile(r"^(s\d+) \[shape=none.*?^>\];\n", re.S | re.M)


def hide_systems(dot_source: str, pattern: str) -> str:
    """Drop from Drake's Graphviz source the systems whose name matches ``pattern`` (a regular
    expression searched in the ``name=`` line, e.g. ``"^log_"`` for the cascade's loggers),
    with every edge to or from them."""
    regex = re.compile(pattern)
    hidden = []

    def drop(match):
        name = re.search(r"name=([^<\n]+)", match.group(0))
        if name and regex.search(name.group(1).strip()):
            hidden.append(match.group(1))
            return ""
        return match.group(0)

    text = _NODE.sub(drop, dot_source)
    if hidden:
        ids = "|".join(hidden)
        text = re.sub(
            rf"^.*\b({ids}):[uy]\d+.*->.*\n|^.*->\s*({ids}):[uy]\d+.*\n", "", text, flags=re.M
        )
    return text


def diagram_svg(
    diagram, path, max_depth: int = 1, *, title: str | None = None, hide: str | None = None
) -> Path:
    """Write ``diagram``'s block diagram (``GetGraphvizString(max_depth)``) as SVG to ``path``.

    Parameters
    ----------
    diagram : pydrake.systems.framework.Diagram
    path : path
        Output file (directories are created).
    max_depth : int
        Nesting depth of sub-diagrams drawn (Drake's ``max_depth``).
    title : str, optional
        Graph label drawn above the diagram.
    hide : str, optional
        Regular expression on system names to leave out (:func:`hide_systems`), e.g.
        ``"^log_"`` drops the cascade's loggers.

    Returns
    -------
    The path written.  The SVG has no external references (fonts are named, not loaded), so it
    can be embedded inline in HTML.
    """
    source = diagram.GetGraphvizString(max_depth=max_depth)
    if hide:
        source = hide_systems(source, hide)
    if title:
        label = title.replace("\\", "\\\\").replace('"', '\\"')
        source = re.sub(
            r"\{", f'{{\nlabel="{label}";\nlabelloc=t;\nfontsize=20;\n', source, count=1
        )
    svg = graphviz_to_svg(source)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(svg)
    return path


def inline_svg(svg_text: str) -> str:
    """SVG text ready to embed in HTML: the XML declaration and DOCTYPE removed."""
    text = re.sub(r"<\?xml[^>]*\?>", "", svg_text)
    text = re.sub(r"<!DOCTYPE[^>]*>", "", text, flags=re.S)
    text = re.sub(r"<!--.*?-->", "", text, flags=re.S)
    return text.strip()


def describe_systems(diagram) -> list[str]:
    """One line per system of ``diagram``: its name, input ports and output ports (with
    sizes), e.g. ``biped_plant  in: motor_voltage_V[2], ...  out: motor_state[4], ...``."""

    def ports(system, kind):
        n = system.num_input_ports() if kind == "in" else system.num_output_ports()
        get = system.get_input_port if kind == "in" else system.get_output_port
        return ", ".join(f"{get(i).get_name()}[{get(i).size()}]" for i in range(n)) or "-"

    systems = diagram.GetSystems()
    width = min(28, max((len(s.get_name()) for s in systems), default=0))
    return [
        f"{s.get_name():{width}s}  in: {ports(s, 'in')}  out: {ports(s, 'out')}" for s in systems
    ]


def write_graphviz(
    diagram, out_dir, stem: str, max_depth: int = 1, *, hide: str | None = None
) -> list[Path]:
    """Write ``diagram.GetGraphvizString(max_depth)`` to ``out_dir/stem.dot`` and, when
    Graphviz's ``dot`` is installed (never installed here), its layout to ``stem.svg``.
    ``hide`` drops systems by name (:func:`hide_systems`).  Returns the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    source = diagram.GetGraphvizString(max_depth=max_depth)
    if hide:
        source = hide_systems(source, hide)
    paths = [out / f"{stem}.dot"]
    paths[0].write_text(source)
    dot = find_dot()
    if dot is not None:
        paths.append(out / f"{stem}.svg")
        paths[1].write_text(graphviz_to_svg(source, dot=dot))
    return paths
