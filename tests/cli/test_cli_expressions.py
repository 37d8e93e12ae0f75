"""`apfcheck scenario check` on hostile expressions: exit 4 with one line naming key and column."""

import subprocess
import sys

import pytest

#: Bounds a hang, never a timing: far above what any run needs on a slow machine.
HANG_S = 3600

HOSTILE = {
    "import": "__import__('os')",
    "attribute": "a.b",
    "lambda": "lambda: 1",
    "huge": "rho+" * 25_000 + "rho",
    "unknown function": "system(rho)",
}


def _run(tmp_path, text):
    path = tmp_path / "user.toml"
    path.write_text(text, encoding="utf-8")
    return subprocess.run([sys.executable, "-m", "apfcheck.cli", "scenario", "check", str(path)],
                          capture_output=True, text=True, timeout=HANG_S)


@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_hostile_expression_exits_4_with_one_line(tmp_path, name):
    expr = HOSTILE[name].replace("'", "\\'")
    doc = ('name = "mine"\n[potential]\nrepulsive = "expression"\n'
           f'expression = "{expr}"\n')
    proc = _run(tmp_path, doc.replace("\\'", "'"))
    assert proc.returncode == 4, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "potential.expression" in lines[0]
    assert "Traceback" not in proc.stderr
    if name != "huge":
        assert "column " in lines[0]


def test_hostile_lyapunov_expression_names_its_table(tmp_path):
    doc = 'name = "mine"\n[[lyapunov]]\nid = "V"\nexpression = "x.__class__"\n'
    proc = _run(tmp_path, doc)
    assert proc.returncode == 4
    assert proc.stderr.strip().count("\n") == 0
    assert "lyapunov[0].expression: column 2:" in proc.stderr


def test_valid_family_scenario_checks_ok(tmp_path):
    doc = ('name = "mine"\n[potential]\nrepulsive = "expression"\n'
           'expression = "piecewise(k_rep/2*(1/rho - 1/rho0)^2, rho <= rho0, 0)"\n')
    proc = _run(tmp_path, doc)
    assert proc.returncode == 0, proc.stderr


# Formulas the grammar accepts but no later command could run (they would crash or hang it):
# each is refused when the file is loaded (exit 4, one line naming the key), whatever the
# command. (name -> (expression, a fragment of the message))
REFUSED_AT_LOAD = {
    "literal 1e19 (int64 overflow in simulate)": ("1e19*rho", "number out of range"),
    "1e300^2": ("1e300^2*rho", "number out of range"),
    "fifteen 1e300 factors (4300-digit limit)": ("*".join(["1e300"] * 15) + "*rho",
                                                 "number out of range"),
    "folded constant": ("1e17*1e17*rho", "constant 1e+34 out of range"),
    "derivative constant": ("0.123456789012345*rho^0.123456789012345", "its derivative in rho"),
    "sqrt(-1)": ("sqrt(-1)*rho", "complex value"),
    "sqrt(-rho)": ("sqrt(-rho)", "complex value"),
    "not real on the free space": ("sqrt(rho - 1)", "not real at rho="),
    "not finite at the goal": ("k_rep/d_goal", "not finite at d_goal=0"),
    "max of 149 operands (150 s in scenario check)": (
        "max(" + ", ".join(f"sin({k}*rho)" for k in range(1, 150)) + ")",
        "max of more than 8 operands"),
    "39-level tower (80 s in equilibria)": ("^".join(["rho"] * 39),
                                            "nests exp and variable powers deeper than 3"),
    "exp(n*log(c)) folds to c^n": ("exp(100000000000000000*log(3))*rho",
                                   "exp of a constant beyond"),
    "product of 40 factors": ("*".join(f"sin({k}*rho)" for k in range(1, 41)), "too costly"),
}


def _expression_scenario(tmp_path, expr):
    path = tmp_path / "user.toml"
    path.write_text('name = "mine"\n[potential]\nrepulsive = "expression"\n'
                    f'expression = "{expr}"\n', encoding="utf-8")
    return path


@pytest.mark.parametrize("name", sorted(REFUSED_AT_LOAD))
def test_costly_or_complex_expressions_are_refused_at_load(tmp_path, name):
    expr, fragment = REFUSED_AT_LOAD[name]
    path = _expression_scenario(tmp_path, expr)
    proc = subprocess.run([sys.executable, "-m", "apfcheck.cli", "scenario", "check", str(path)],
                          capture_output=True, text=True, timeout=HANG_S)
    assert proc.returncode == 4, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert lines[0].startswith("apfcheck: error: potential.expression: "), lines[0]
    assert fragment in lines[0], lines[0]


@pytest.mark.parametrize("expr", ["1e300^2*rho", "sqrt(-rho)"])
def test_simulate_refuses_at_load_instead_of_crashing(tmp_path, expr):
    # Not an internal error (exit 3) from a numba int64 overflow or a complex128 force.
    path = _expression_scenario(tmp_path, expr)
    proc = subprocess.run([sys.executable, "-m", "apfcheck.cli", "simulate", "-s", str(path),
                           "--steps", "5"], capture_output=True, text=True, timeout=HANG_S)
    assert proc.returncode == 4, proc.stdout + proc.stderr
    assert proc.stderr.strip().count("\n") == 0 and "potential.expression" in proc.stderr


def test_verify_refuses_a_complex_potential_at_load(tmp_path):
    # Not a run that reports ERROR verdicts.
    path = _expression_scenario(tmp_path, "sqrt(-1)*rho")
    proc = subprocess.run([sys.executable, "-m", "apfcheck.cli", "verify", "-s", str(path),
                           "--out", str(tmp_path / "out")], capture_output=True, text=True,
                          timeout=HANG_S)
    assert proc.returncode == 4, proc.stdout[-2000:] + proc.stderr
    assert "potential.expression: column 1: complex value" in proc.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("expr", "fragment"), [
    ("sqrt(-1)*U", "lyapunov[0].expression: column 1: complex value"),
    ("sqrt(-U)", "lyapunov[0].expression: not real at U="),
    ("log(U)", "lyapunov[0].expression: not finite at U=0"),
    ("(x - gx)^2 + sqrt(x - 5)", "lyapunov[0].expression: not real at"),
])
def test_complex_lyapunov_candidate_is_refused_not_inconclusive(tmp_path, expr, fragment):
    doc = f'name = "mine"\n[[lyapunov]]\nid = "V"\nexpression = "{expr}"\n'
    proc = _run(tmp_path, doc)
    assert proc.returncode == 4, proc.stdout + proc.stderr
    assert proc.stderr.strip().count("\n") == 0
    assert fragment in proc.stderr, proc.stderr


def test_accepted_side_of_each_bound_still_loads(tmp_path):
    for expr in ("1e17*rho", "max(" + ", ".join(f"sin({k}*rho)" for k in range(1, 9)) + ")",
                 "k_rep*exp(-rho^rho^rho)", "sqrt(rho)*exp(-rho/rho0)",
                 "0.5*k_rep*max(1/rho - 1/rho0, 0)^2", "abs(1/rho - 1/rho0)^3"):
        proc = _run(tmp_path, 'name = "mine"\n[potential]\nrepulsive = "expression"\n'
                              f'expression = "{expr}"\n')
        assert proc.returncode == 0, (expr, proc.stderr)
