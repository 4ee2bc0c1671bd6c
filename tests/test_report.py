"""`unified report --quick` runs end to end and writes every table and figure."""
from conftest import run_cli


def test_report_writes_every_section_table_and_figure(tmp_path):
    out = run_cli("report", "--quick", "--out", tmp_path, timeout=900)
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
    from unified import demos
    for name in demos.available():
        assert f"### {name}" in text and "error" in text
    import re
    assert not re.search(r"\bnan\b", text.lower().replace("no nan", "")), "NaN in a table"
