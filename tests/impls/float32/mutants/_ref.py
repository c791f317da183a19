"""The generated float32 reference of a bundled spec (generated/numpy/<name>.py), for mutants."""
import importlib.util
import os

_GEN = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "..", "generated", "numpy")


def load(name):
    spec = importlib.util.spec_from_file_location(f"isval_gen_{name}", os.path.join(_GEN, f"{name}.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
