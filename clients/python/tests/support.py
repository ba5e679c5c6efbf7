"""What the client's tests share: the evalharness binary under test and a way to run it."""

import os
import shutil
import subprocess
import tempfile

# The binary and source tree come from tests/python/run_client_tests.sh (or the caller's
# environment); the tests need the real CLI to make their databases, so there is no fallback.
BIN = os.environ.get("EVALHARNESS_BIN", "")
SOURCE_DIR = os.environ.get(
    "EVALHARNESS_SOURCE_DIR",
    os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "..")))
HERE = os.path.dirname(os.path.abspath(__file__))


def require_binary():
    """Raises unless $EVALHARNESS_BIN names an executable evalharness."""
    if not BIN or not os.access(BIN, os.X_OK):
        raise RuntimeError("set EVALHARNESS_BIN to the built evalharness (tests/python/"
                           "run_client_tests.sh BIN does); got %r" % BIN)


class Workspace:
    """A temporary folder in which the binary runs with no user registrations or database."""

    def __init__(self, prefix):
        require_binary()
        self.dir = tempfile.mkdtemp(prefix=prefix)
        self.env = {k: v for k, v in os.environ.items()
                    if k not in ("EVALHARNESS_DB", "EVALHARNESS_AGENTS", "EVALHARNESS_TASKS",
                                 "EVALHARNESS_TORCH_MODULE", "PYTHONPATH")}
        # Agents and tasks registered in the developer's ~/.config must not leak into a test.
        self.env["XDG_CONFIG_HOME"] = os.path.join(self.dir, ".config")

    def path(self, name):
        """The absolute path of ``name`` inside the workspace."""
        return os.path.join(self.dir, name)

    def eh(self, *args, check=True):
        """Runs ``evalharness ARGS`` in the workspace; returns the CompletedProcess."""
        r = subprocess.run([BIN] + list(args), cwd=self.dir, env=self.env, capture_output=True,
                           text=True, timeout=120)
        if check and r.returncode != 0:
            raise AssertionError("evalharness %s: exit %d\n%s" % (" ".join(args), r.returncode,
                                                                  r.stderr[-4000:]))
        return r

    def close(self):
        """Removes the workspace."""
        shutil.rmtree(self.dir, ignore_errors=True)
