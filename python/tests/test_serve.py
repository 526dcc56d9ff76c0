"""``python -m rl_actor serve``: the JSON-lines protocol of ``launcher env``."""

import json
import signal
import subprocess
import sys
import unittest


class ServeTest(unittest.TestCase):
    def test_session(self):
        lines = [
            '{"cmd":"step","action":0}',
            '{"cmd":"reset","seed":7}',
            "",
            '{"cmd":"step","action":1}',
            '{"cmd":"step","action":9}',
            '{"cmd":"reset","state":[0,0]}',
            '{"cmd":"step","action":1,"x":0}',
            "nope",
        ]
        r = subprocess.run([sys.executable, "-m", "rl_actor", "serve", "gym:CartPole-v1"], input="\n".join(lines) + "\n",
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 0, r.stderr)
        out = [json.loads(line) for line in r.stdout.splitlines()]
        self.assertEqual(len(out), 7)  # one answer per non-blank line
        self.assertIn("before reset", out[0]["error"])
        self.assertEqual(len(out[1]["obs"]), 4)
        self.assertEqual(set(out[2]), {"obs", "reward", "terminated", "truncated"})
        self.assertEqual(out[2]["reward"], 1.0)
        self.assertIn("0..2", out[3]["error"])
        self.assertIn("state", out[4]["error"])
        self.assertIn("unknown field", out[5]["error"])
        self.assertIn("not JSON", out[6]["error"])

    def test_on_sigusr1_it_prints_where_it_is_and_serves_on(self):
        # What the learner sends a server that did not answer in time, before it kills it.
        p = subprocess.Popen([sys.executable, "-m", "rl_actor", "serve", "gym:CartPole-v1"], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            p.stdin.write('{"cmd":"reset","seed":1}\n')
            p.stdin.flush()
            self.assertIn("obs", json.loads(p.stdout.readline()))  # serving: faulthandler is registered
            p.send_signal(signal.SIGUSR1)
            p.stdin.write('{"cmd":"step","action":0}\n')
            p.stdin.flush()
            self.assertIn("reward", json.loads(p.stdout.readline()))
            p.stdin.close()
            self.assertEqual(p.wait(timeout=30), 0)
            err = p.stderr.read()
        finally:
            p.kill()
            p.wait()
        self.assertIn("(most recent call first):", err)
        self.assertIn("in serve", err)

    def test_what_python_cannot_read_is_an_error_and_the_session_goes_on(self):
        lines = [
            '{"cmd":"reset","seed":1}',
            '{"cmd":"step","action":0,"action":1}',  # a field twice: refused, as launcher env refuses it
            "[" * 100_000,  # nesting deeper than Python's recursion limit
            '{"cmd":"reset","seed":' + "9" * 5000 + "}",  # an integer longer than Python reads
            '{"cmd":"step","action":1}',
        ]
        r = subprocess.run([sys.executable, "-m", "rl_actor", "serve", "gym:CartPole-v1"], input="\n".join(lines) + "\n",
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 0, r.stderr)
        out = [json.loads(line) for line in r.stdout.splitlines()]
        self.assertEqual(len(out), 5, r.stdout)
        self.assertEqual(out[1], {"error": "field 'action' is given twice"})
        self.assertIn("RecursionError", out[2]["error"])
        self.assertIn("not JSON", out[3]["error"])
        self.assertEqual(out[4]["reward"], 1.0)

    def test_a_gym_module_that_raises_is_one_line(self):
        import os
        import tempfile

        with tempfile.TemporaryDirectory() as d:
            with open(os.path.join(d, "raising_mod.py"), "w") as f:
                f.write("raise RuntimeError('boom')\n")
            env = dict(os.environ, PYTHONPATH=d)
            r = subprocess.run([sys.executable, "-m", "rl_actor", "describe", "gym:CartPole-v1", "--gym-module",
                                "raising_mod"], capture_output=True, text=True, timeout=60, env=env)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertEqual(r.stderr.strip(), "rl_actor describe: --gym-module raising_mod: cannot import it: RuntimeError: boom")

    def test_same_seed_same_start(self):
        run = lambda: subprocess.run([sys.executable, "-m", "rl_actor", "serve", "acrobot-v1"],
                                     input='{"cmd":"reset","seed":3}\n', capture_output=True, text=True, timeout=60)
        self.assertEqual(run().stdout, run().stdout)


if __name__ == "__main__":
    unittest.main()
