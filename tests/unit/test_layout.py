"""The repository's layout rules: cases/ holds data, not scripts; nothing edits sys.path; the
validation scripts, benchmarks and the framework use only the solvers' public names."""

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PRIVATE = re.compile(r"^\s*(from solvers\.\w+(\.\w+)* import _\w+|from solvers\.\w+\._\w+ import"
                     r"|import solvers\.\w+\._\w+)", re.M)
# A benchmark of the fully nonlinear BEM's compiled mixed-system kernel itself (it times the
# kernel apart from the step, as the kernel tests test it apart).
KERNEL_BENCHMARKS = {"benchmarks/fnbem_step.py"}


def tracked(pattern: str) -> list[str]:
    out = subprocess.run(["git", "ls-files", pattern], cwd=ROOT, capture_output=True,
                         text=True, check=True)
    return out.stdout.split()


def test_cases_hold_no_python_files():
    assert [p for p in tracked("cases") if p.endswith(".py")] == []


def test_nothing_edits_sys_path():
    found = [p for p in tracked("*.py") if p != "tests/unit/test_layout.py"
             and re.search(r"sys\.path\.(insert|append)", (ROOT / p).read_text())]
    assert found == []


def test_only_a_solver_and_its_tests_import_its_private_modules():
    found = [p for p in tracked("*.py")
             if p.split("/")[0] in ("cases", "cosim", "cosim_validation", "benchmarks", "docs")
             and p not in KERNEL_BENCHMARKS and PRIVATE.search((ROOT / p).read_text())]
    assert found == []


def test_the_private_import_pattern_matches_what_it_should():
    assert PRIVATE.search("from solvers.mps import _kernels as K")
    assert PRIVATE.search("    from solvers.fnbem._kernels import mixed_system")
    assert PRIVATE.search("import solvers.bem._reference")
    assert not PRIVATE.search("from solvers.mps import FLUID, MPSSolver")
    assert not PRIVATE.search("from solvers.mps.matching import fluid_head")
