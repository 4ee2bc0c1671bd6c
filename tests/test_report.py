"""`unified report --quick` runs end to end and writes every table and figure (its demo
sweep on two demos: every demo runs in tests/test_demos.py)."""
from conftest import run_cli


def test_report_writes_every_section_table_and_figure(tmp_path):
    swept = ("chain", "dam_break")
    out = run_cli("report", "--quick", "--out", tmp_path, "--demos", ",".join(swept),
                  timeout=900)
    assert out.returncode == 0, out.stderr
    text = (tmp_path / "REPORT.md").read_text()
    for heading in ("## Integrators on the orbit", "## Bead on a wire",
                    "## Constraint solvers on a hanging chain",
                    "## Substeps against iterations at equal cost",
                    "## Stability on stiff and extreme cases",
                    "## Contacts: tipping, rolling, restitution, stacks, piles",
                    "## Fluids: still and deep tanks, dam break, floating boxes",
                    "## Every demo: error against cost"):
        assert heading in text, heading
    for figure in ("orbit_error_vs_h", "orbit_error_vs_time", "solvers_vs_iterations",
                   "solvers_vs_time"):
        png = tmp_path / "report" / f"{figure}.png"
        assert png.stat().st_size > 1000 and f"report/{figure}.png" in text
    sweep = text[text.index("## Every demo: error against cost"):]
    assert sweep.count("### ") == len(swept)
    for name in swept:
        table = sweep[sweep.index(f"### {name}"):]
        assert "failed" not in table.split("###")[1] and "error" in table, table[:300]
    import re
    assert not re.search(r"\bnan\b", text.lower().replace("no nan", "")), "NaN in a table"

    # --only reruns the named sections in place and leaves the rest as they were
    heading = "## Bead on a wire: a penalty spring against a projection\n"
    marked = text.replace(heading, heading + "STALE LINE\n")
    (tmp_path / "REPORT.md").write_text(marked)
    out = run_cli("report", "--quick", "--out", tmp_path, "--only", "bead", timeout=300)
    assert out.returncode == 0, out.stderr
    again = (tmp_path / "REPORT.md").read_text()
    assert "STALE LINE" not in again and again.count("## Bead on a wire") == 1
    bead = again.index("## Bead on a wire")
    assert again[:bead] == text[:bead]
    rest = again.index("## Constraint solvers on a hanging chain")
    assert again[rest:] == text[text.index("## Constraint solvers on a hanging chain"):]


def test_report_only_refuses_an_unknown_section_and_needs_a_report(tmp_path):
    out = run_cli("report", "--quick", "--only", "contacts,contcts", "--out", tmp_path,
                  timeout=120)
    assert out.returncode == 2 and "contcts" in out.stderr and "Traceback" not in out.stderr
    out = run_cli("report", "--quick", "--only", "contacts", "--out", tmp_path, timeout=120)
    assert out.returncode == 2 and "REPORT.md" in out.stderr


def test_report_refuses_an_unknown_demo_before_any_work():
    out = run_cli("report", "--quick", "--demos", "chain,chian", timeout=120)
    assert out.returncode == 2
    assert "unknown scene 'chian'" in out.stderr and "Traceback" not in out.stderr
