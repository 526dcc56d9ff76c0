"""``python -m rl_actor describe`` and its errors, and the env checks."""

import json
import subprocess
import sys
import unittest

import numpy as np

from rl_actor import envs


def describe(*args):
    return subprocess.run([sys.executable, "-m", "rl_actor", "describe", *args], capture_output=True, text=True,
                          timeout=60)


class DescribeTest(unittest.TestCase):
    def test_cartpole(self):
        r = describe("gym:CartPole-v1")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(json.loads(r.stdout), {"env": "gym:CartPole-v1", "gym_id": "CartPole-v1", "obs_dim": 4,
                                                "n_actions": 2, "max_episode_steps": 500})

    def test_builtin_name_maps_to_its_twin(self):
        r = describe("acrobot-v1")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(json.loads(r.stdout)["gym_id"], "Acrobot-v1")

    def test_unknown_id(self):
        r = describe("gym:NoSuchEnv-v0")
        self.assertEqual(r.returncode, 2)
        self.assertIn("NoSuchEnv-v0", r.stderr)

    def test_continuous_actions(self):
        r = describe("gym:Pendulum-v1")
        self.assertEqual(r.returncode, 2)
        self.assertIn("not Discrete", r.stderr)

    def test_too_many_observations(self):
        # A registered env of our own with more observations than a transition carries.
        r = describe("gym:Wide-v0", "--gym-module", "tests.wide_env")
        self.assertEqual(r.returncode, 2, r.stdout)
        self.assertIn("1025 observations", r.stderr)
        self.assertIn("at most 1024", r.stderr)

    def test_a_discrete_observation_is_one_hot(self):
        r = describe("gym:FrozenLake-v1")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(json.loads(r.stdout)["obs_dim"], 16)
        s = envs.EnvSet("gym:FrozenLake-v1", 1, 16, 4, 0, 0)
        expected = np.zeros(16, np.float32)
        expected[0] = 1.0  # FrozenLake starts in state 0
        np.testing.assert_array_equal(s.obs[0], expected)
        s.close()

    def test_a_dict_of_spaces_is_flattened_in_sorted_key_order(self):
        import tests.wide_env  # noqa: F401 registers Mixed-v0 and Unsized-v0

        self.assertEqual(envs.describe("gym:Mixed-v0")["obs_dim"], 11)
        s = envs.EnvSet("gym:Mixed-v0", 1, 11, 2, 0, 0)
        bits, cell, pos = [1, 0], [0, 1, 0], [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]  # cell 2 of start 1: the second of 3
        np.testing.assert_array_equal(s.obs[0], np.array(bits + cell + pos, np.float32))
        s.close()
        with self.assertRaises(envs.EnvError) as cm:
            envs.describe("gym:Unsized-v0")
        self.assertIn("has no fixed length", str(cm.exception))

    def test_missing_module(self):
        r = describe("gym:CartPole-v1", "--gym-module", "no_such_module_xyz")
        self.assertEqual(r.returncode, 2)
        self.assertIn("no_such_module_xyz", r.stderr)


class EnvChecksTest(unittest.TestCase):
    def test_wrong_size_is_refused_naming_both(self):
        with self.assertRaises(envs.EnvError) as cm:
            envs.EnvSet("gym:CartPole-v1", 1, 6, 3, 0, 0)
        self.assertIn("gives 4 observations and 2 actions, the run spec says 6 and 3", str(cm.exception))

    def test_nan_observation_names_env_and_step(self):
        import tests.wide_env  # noqa: F401 registers NaNAt3-v0

        s = envs.EnvSet("gym:NaNAt3-v0", 1, 2, 2, 0, 0)
        buf = (np.zeros((1, 2), np.float32), np.zeros(1, np.float32), np.zeros(1, np.uint8))
        s.step(np.array([0]), *buf)
        s.step(np.array([0]), *buf)
        with self.assertRaises(envs.EnvError) as cm:
            s.step(np.array([0]), *buf)
        self.assertIn("gym:NaNAt3-v0", str(cm.exception))
        self.assertIn("step 3", str(cm.exception))

    def test_seeds_differ_per_actor_and_env(self):
        seeds = {envs.env_seed(7, i, e) for i in range(3) for e in range(4)}
        self.assertEqual(len(seeds), 12)
        self.assertEqual(envs.env_seed(7, 1, 2), envs.env_seed(7, 1, 2))


if __name__ == "__main__":
    unittest.main()
