"""The client as an installed package: what it ships, its version, and that the version is the
protocol version the evalharness binary speaks."""

import importlib.metadata
import json
import os
import sys
import unittest

import evalharness_client
from evalharness_client import PROTOCOL_MINOR_VERSION, PROTOCOL_VERSION, PROTOCOL_VERSION_INFO

import support


def _one_run_args(workspace, command, name):
    # One short arcade run in state mode: the cheapest run that starts an external agent.
    return ["run", "--category", "C1", "--tasks", "arcade/breakout", "--seeds", "1",
            "--steps", "100", "--eval-every", "0", "--eval-episodes", "1", "--observation",
            "state", "--workers", "1", "--no-report", "--agent-command", command,
            "--agent-name", name, "--db", workspace.path("eh.db")]


class PackageTest(unittest.TestCase):
    def test_imports_the_installed_copy(self):
        # run_client_tests.sh installs the package and says so; the source tree must not be
        # what is imported then, or a file missing from the package would go unnoticed.
        if os.environ.get("EVALHARNESS_CLIENT_INSTALLED") != "1":
            self.skipTest("not run by tests/python/run_client_tests.sh (no installed copy)")
        source = os.path.realpath(os.path.join(support.SOURCE_DIR, "clients", "python"))
        here = os.path.realpath(evalharness_client.__file__)
        self.assertFalse(here.startswith(source + os.sep), here)
        self.assertIn("site-packages", here)

    def test_version_is_the_protocol_version(self):
        self.assertEqual(PROTOCOL_VERSION_INFO, (PROTOCOL_VERSION, PROTOCOL_MINOR_VERSION))
        expected = "%d.%d" % PROTOCOL_VERSION_INFO
        self.assertEqual(evalharness_client.__version__, expected)
        if os.environ.get("EVALHARNESS_CLIENT_INSTALLED") == "1":
            # The installed metadata came from the same constant (setuptools' attr:).
            self.assertEqual(importlib.metadata.version("evalharness-client"), expected)

    def test_ships_no_copy_of_the_cells(self):
        # Cell definitions come from the database the binary wrote (results.load_categories):
        # a copy here could drift from the binary's.
        package = os.path.dirname(evalharness_client.__file__)
        self.assertFalse(os.path.exists(os.path.join(package, "categories.json")))


class AgainstTheBinaryTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.ws = support.Workspace("eh-pyclient-package-")

    @classmethod
    def tearDownClass(cls):
        cls.ws.close()

    def test_binary_speaks_the_package_version(self):
        # The binary's --version is its own release, not the protocol's: the protocol version
        # it speaks is what its hello says to an agent, so ask it by running one.
        out = self.ws.path("hello.json")
        command = "%s %s %s" % (sys.executable, os.path.join(support.HERE, "hello_agent.py"), out)
        self.ws.eh(*_one_run_args(self.ws, command, "hello"))
        with open(out, encoding="utf-8") as f:
            hello = json.load(f)
        spoken = "%d.%d" % (hello["protocol"], hello["protocol_minor"])
        self.assertEqual(spoken, evalharness_client.__version__)
        if os.environ.get("EVALHARNESS_CLIENT_INSTALLED") == "1":
            self.assertEqual(spoken, importlib.metadata.version("evalharness-client"))

    def test_random_agent_example_runs_on_the_installed_package(self):
        # The example imports the package plainly: this interpreter sees only the installed one.
        example = os.path.join(support.SOURCE_DIR, "clients", "python", "examples",
                               "random_agent.py")
        args = _one_run_args(self.ws, "%s %s" % (sys.executable, example), "py-random")
        self.ws.eh(*args)
        r = self.ws.eh("--db", self.ws.path("eh.db"), "query", "--format", "json",
                       "SELECT status, error FROM runs WHERE agent = 'py-random'")
        rows = json.loads(r.stdout)
        self.assertEqual([row["status"] for row in rows], ["done"], rows)


if __name__ == "__main__":
    unittest.main()
