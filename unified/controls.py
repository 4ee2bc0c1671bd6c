"""How a scene can be viewed: the drawing options and the interactive window's controls,
shown by `H` in the window and by `unified run --help` (kept apart from render.py so the
command line need not import GGUI to list them)."""

COLOR_MODES = ("group", "phase", "velocity", "density")
FLUID_MODES = ("surface", "particles")

CONTROLS = (
    ("left drag", "orbit the camera"),
    ("right drag, + / -", "zoom"),
    ("space", "pause / go on"),
    ("R", "reset the scene to its first frame"),
    ("S", "save a screenshot NAME_000.png"),
    ("C", "next colour mode: group, phase, velocity, density"),
    ("H", "show / hide this help"),
    ("Esc", "quit"),
)


def help_text(indent="  "):
    width = max(len(k) for k, _ in CONTROLS)
    return "\n".join(f"{indent}{k:<{width}}  {what}" for k, what in CONTROLS)
