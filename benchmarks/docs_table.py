"""Shared by the benchmarks: replace a table in docs/PERFORMANCE.md between its markers."""
from pathlib import Path

DOC = Path(__file__).resolve().parent.parent / "docs" / "PERFORMANCE.md"


def write_table(marker, table):
    """Put `table` between <!-- {marker}:START --> and <!-- {marker}:END -->."""
    text = DOC.read_text()
    start, end = f"<!-- {marker}:START -->", f"<!-- {marker}:END -->"
    if start not in text:
        text += f"\n{start}\n{end}\n"
    head, rest = text.split(start)
    _, tail = rest.split(end)
    DOC.write_text(f"{head}{start}\n{table}\n{end}{tail}")
    print(f"updated {DOC}")


def machine(precision="f32"):
    import os
    import platform

    import taichi as ti
    return (f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
            f"Taichi {'.'.join(map(str, ti.__version__))}, arch cpu, {precision}")
