"""Independent checks of the derived equations of motion (e.g. against MuJoCo)."""
