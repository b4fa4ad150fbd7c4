"""Source for a test subprocess: a meta-path finder that makes pybullet (and so sim_bridge,
whose package imports it) unimportable. Prepend it to a `python -c` script (issue #12)."""

REFUSE_PYBULLET = """
import importlib, sys

class NoPybullet:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] == "pybullet":
            raise ImportError(f"{name} is made unimportable by this test")
        return None

sys.meta_path.insert(0, NoPybullet())
"""
