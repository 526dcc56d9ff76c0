"""``python -m rl_actor serve``: the JSON-lines protocol of ``launcher env``."""

import json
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

    def test_same_seed_same_start(self):
        run = lambda: subprocess.run([sys.executable, "-m", "rl_actor", "serve", "acrobot-v1"],
                                     input='{"cmd":"reset","seed":3}\n', capture_output=True, text=True, timeout=60)
        self.assertEqual(run().stdout, run().stdout)


if __name__ == "__main__":
    unittest.main()
