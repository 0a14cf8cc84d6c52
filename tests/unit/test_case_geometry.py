"""One geometry per case file: where a hybrid case states a length or depth in more than one
solver table (the particle tank and the lower BEM region, the restoring term's level, the
fully nonlinear BEM's matching line, gauge and damping positions), the copies agree."""

import copy
import tomllib
from pathlib import Path

import pytest

CASES = sorted((Path(__file__).resolve().parents[2] / "cases").glob("**/*.toml"))


def _close(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-9 * max(1.0, abs(a), abs(b))


def geometry_mismatches(data: dict) -> list[str]:
    """Every pair of repeated geometric numbers in one case (a dict read from its TOML) that
    disagree, as 'key = value, but key = value'."""
    solvers = data.get("solvers", {})
    bem = [(n, s) for n, s in solvers.items() if s.get("type") == "bem"]
    out = []

    def differ(key_a, a, key_b, b):
        if not _close(a, b):
            out.append(f"{key_a} = {a}, but {key_b} = {b}")

    for name, s in solvers.items():
        tank = s.get("tank", {})
        length = tank.get("length", s.get("length"))
        if s.get("type") == "mps" and length is not None:
            for x in s.get("gauges", []):
                if not 0.0 <= x <= length:
                    out.append(f"solvers.{name}.gauges has {x}, outside the tank [0, {length}]")
            x_end = s.get("damping", {}).get("x_end")
            if x_end is not None and x_end > length + 1e-9:
                out.append(f"solvers.{name}.damping.x_end = {x_end} > tank.length = {length}")
    if len(bem) != 1:
        return out
    lname, lower = bem[0]
    d = lower.get("matching_depth")
    for name, s in solvers.items():
        if name == lname:
            continue
        if s.get("type") == "mps" and s.get("tank", {}).get("bottom") == "matching":
            tank = s["tank"]
            differ(f"solvers.{name}.tank.length", tank["length"], f"solvers.{lname}.length",
                   lower["length"])
            differ(f"solvers.{name}.tank.depth", tank["depth"],
                   f"solvers.{lname}.matching_depth", d)
        if s.get("type") == "fnbem" and "matching_depth" in s:
            for key in ("length", "depth", "matching_depth"):
                differ(f"solvers.{name}.{key}", s[key], f"solvers.{lname}.{key}", lower[key])
            line = s.get("output", {}).get("line_depth")
            if line is not None:
                differ(f"solvers.{name}.output.line_depth", line,
                       f"solvers.{lname}.matching_depth", d)
    for k, ex in enumerate(data.get("exchange", [])):
        for t in ex.get("transfers", []):
            if t.get("type") == "restore" and "level" in t:
                differ(f"exchange[{k}] restore level", t["level"],
                       f"-solvers.{lname}.matching_depth", -d)
    return out


@pytest.mark.parametrize("path", CASES, ids=lambda p: str(p.relative_to(p.parents[1])))
def test_repeated_geometry_agrees(path):
    assert geometry_mismatches(tomllib.loads(path.read_text())) == []


def test_a_hybrid_with_a_changed_depth_is_caught():
    """Negative control: case (b) with the matching line moved in the BEM table only."""
    case_b = next(p for p in CASES if p.name == "case_b.toml" and p.parent.name == "wave_channel")
    data = tomllib.loads(case_b.read_text())
    assert geometry_mismatches(data) == []
    moved = copy.deepcopy(data)
    moved["solvers"]["lower"]["matching_depth"] = 0.15
    found = geometry_mismatches(moved)
    assert "solvers.upper.tank.depth = 0.1525, but solvers.lower.matching_depth = 0.15" in found
    assert any(m.startswith("exchange[0] restore level = -0.1525") for m in found), found
    longer = copy.deepcopy(data)
    longer["solvers"]["upper"]["tank"]["length"] = 4.0
    found = geometry_mismatches(longer)
    assert "solvers.upper.tank.length = 4.0, but solvers.lower.length = 5.0" in found
    assert any("gauges" in m for m in found) is False        # 1, 2, 3 m stay inside 4 m
    assert "solvers.upper.damping.x_end = 5.0 > tank.length = 4.0" in found


def test_the_particle_free_hybrid_line_depth_is_checked():
    fb = next(p for p in CASES if p.name == "fnbem_bem_b.toml")
    data = tomllib.loads(fb.read_text())
    data["solvers"]["upper"]["output"]["line_depth"] = 0.2
    assert geometry_mismatches(data) == [
        "solvers.upper.output.line_depth = 0.2, but solvers.lower.matching_depth = 0.15"]
