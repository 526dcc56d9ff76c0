"""``EnvSet.step``: the K results of a step are checked together, and a fault still names the env id, the
environment's index, the step and what was wrong; ``--random``'s uniform actions; ``gym-speed``; the actor's
one BLAS thread."""

import json
import os
import subprocess
import sys
import unittest
from unittest import mock

import numpy as np

from rl_actor import cli, envs
from rl_actor.policy import UNIFORM_BLOCK, Uniform
from tests.wide_env import Faulty

NAME = "gym:Faulty-v0"


def envset(k: int, plan: dict, end: int | None = None) -> envs.EnvSet:
    Faulty.start(plan, end)
    return envs.EnvSet(NAME, k, 2, 2, 0, 0)


def buffers(k: int):
    return np.zeros((k, 2), np.float32), np.zeros(k, np.float32), np.zeros(k, np.uint8)


def fault(k: int, plan: dict, steps: int) -> str:
    s = envset(k, plan)
    with unittest.TestCase().assertRaises(envs.EnvError) as cm:
        for _ in range(steps):
            s.step(np.zeros(k, np.uint32), *buffers(k))
    return str(cm.exception)


class EnvSetStepTest(unittest.TestCase):
    def test_results_flags_and_auto_reset(self):
        s = envset(3, {}, end=2)
        next_obs, rewards, flags = buffers(3)
        self.assertEqual(s.step(np.array([0, 1, 0], np.uint32), next_obs, rewards, flags), [])
        np.testing.assert_array_equal(next_obs, [[0, 1], [1, 1], [2, 1]])
        np.testing.assert_array_equal(s.obs, next_obs)
        np.testing.assert_array_equal(rewards, [-1, -1, -1])
        np.testing.assert_array_equal(flags, [0, 0, 0])
        # Step 2 ends every episode: next_obs keeps the final observations, obs the reset ones.
        self.assertEqual(s.step(np.array([1, 1, 0], np.uint32), next_obs, rewards, flags), [0, 1, 2])
        np.testing.assert_array_equal(next_obs, [[0, 2], [1, 2], [2, 2]])
        np.testing.assert_array_equal(flags, [1, 1, 1])
        np.testing.assert_array_equal(s.obs, [[0, 0], [1, 0], [2, 0]])
        self.assertEqual(s.steps, 2)

    def test_actions_reach_the_env_as_numpy_int64_like_gymnasiums_own_samples(self):
        s = envset(2, {})
        s.step(np.array([1, 0], np.uint32), *buffers(2))
        self.assertEqual([type(a) for a in Faulty.actions], [np.int64, np.int64])
        self.assertEqual([int(a) for a in Faulty.actions], [1, 0])

    def test_wrong_shape_names_env_index_and_step(self):
        err = fault(4, {2: (2, "obs", np.zeros(3, np.float32))}, 3)
        self.assertEqual(
            err, f"{NAME} (environment 2) returned an observation of shape (3,) at step 2, the run spec says (2,)"
        )

    def test_a_shape_that_would_broadcast_is_refused(self):
        # Every env returning one value: a (K, 1) block numpy would broadcast into (K, 2) without the check.
        err = fault(2, {0: (1, "obs", np.zeros(1, np.float32)), 1: (1, "obs", np.zeros(1, np.float32))}, 1)
        self.assertEqual(
            err, f"{NAME} (environment 0) returned an observation of shape (1,) at step 1, the run spec says (2,)"
        )
        err = fault(2, {1: (1, "obs", 5.0)}, 1)
        self.assertIn("(environment 1) returned an observation of shape () at step 1", err)

    def test_nan_observation_names_the_first_faulty_env(self):
        bad = np.array([np.nan, 0.0], np.float32)
        err = fault(4, {1: (3, "obs", bad), 3: (3, "obs", bad)}, 3)
        self.assertEqual(err, f"{NAME} (environment 1) returned a non-finite observation [nan, 0.0] at step 3")

    def test_an_observation_that_is_not_numbers(self):
        err = fault(2, {1: (1, "obs", "abc")}, 1)
        self.assertEqual(err, f"{NAME} (environment 1) returned an observation 'abc' that is not an array of numbers "
                              "at step 1")

    def test_non_finite_reward(self):
        err = fault(4, {3: (2, "reward", float("inf"))}, 2)
        self.assertEqual(err, f"{NAME} (environment 3) returned a non-finite reward inf at step 2")

    def test_a_reward_that_is_not_a_number(self):
        err = fault(3, {0: (1, "reward", None)}, 1)
        self.assertEqual(err, f"{NAME} (environment 0) returned a reward None that is not a number at step 1")

    def test_observation_faults_come_before_reward_faults(self):
        err = fault(2, {0: (1, "reward", float("nan")), 1: (1, "obs", np.array([np.inf, 0], np.float32))}, 1)
        self.assertIn("(environment 1) returned a non-finite observation [inf, 0.0] at step 1", err)

    def test_bad_reset_observation_after_an_episode(self):
        Faulty.start({1: (2, "reset", np.array([0, np.nan], np.float32))}, end=2)
        s = envs.EnvSet(NAME, 2, 2, 2, 0, 0)
        s.step(np.zeros(2, np.uint32), *buffers(2))
        with self.assertRaises(envs.EnvError) as cm:
            s.step(np.zeros(2, np.uint32), *buffers(2))
        self.assertEqual(str(cm.exception), f"{NAME} (environment 1) returned a non-finite reset observation "
                                            "[0.0, nan] at step 2")

    def test_a_reward_numpy_can_take_as_a_number_is_accepted(self):
        # float() takes a 0-d array and numpy scalars, as the per-env check always did.
        s = envset(3, {0: (1, "reward", np.float32(0.5)), 1: (1, "reward", np.array(2.0)), 2: (1, "reward", 3)})
        _, rewards, _ = b = buffers(3)
        s.step(np.zeros(3, np.uint32), *b)
        np.testing.assert_array_equal(rewards, [0.5, 2.0, 3.0])


class UniformTest(unittest.TestCase):
    def test_uniform_actions_over_many_blocks(self):
        u = Uniform(3, 4, np.random.default_rng(1))
        steps = 3 * UNIFORM_BLOCK + 10
        drawn = np.array([u()[0].copy() for _ in range(steps)])
        self.assertEqual((drawn.shape, drawn.dtype), ((steps, 4), np.uint32))
        self.assertTrue(((drawn >= 0) & (drawn < 3)).all())
        np.testing.assert_allclose(np.bincount(drawn.ravel(), minlength=3) / drawn.size, [1 / 3] * 3, atol=0.03)
        self.assertFalse((drawn[:UNIFORM_BLOCK] == drawn[UNIFORM_BLOCK : 2 * UNIFORM_BLOCK]).all())
        _, prob = u()
        self.assertEqual(prob.dtype, np.float32)
        np.testing.assert_array_equal(prob, np.float32(1 / 3))

    def test_same_seed_same_actions(self):
        a, b = Uniform(2, 3, np.random.default_rng(7)), Uniform(2, 3, np.random.default_rng(7))
        for _ in range(UNIFORM_BLOCK + 1):
            np.testing.assert_array_equal(a()[0], b()[0])


def rl_actor(*args):
    return subprocess.run([sys.executable, "-m", "rl_actor", *args], capture_output=True, text=True, timeout=60)


class GymSpeedTest(unittest.TestCase):
    def test_one_json_line_per_env(self):
        r = rl_actor("gym-speed", "gym:CartPole-v1", "acrobot-v1", "--seconds", "0.1")
        self.assertEqual(r.returncode, 0, r.stderr)
        lines = [json.loads(line) for line in r.stdout.splitlines()]
        self.assertEqual([(v["env"], v["gym_id"]) for v in lines],
                         [("gym:CartPole-v1", "CartPole-v1"), ("acrobot-v1", "Acrobot-v1")])
        for v in lines:
            self.assertGreaterEqual(v["seconds"], 0.1)
            self.assertGreaterEqual(v["steps"], 1000)
            self.assertAlmostEqual(v["steps_per_s"], v["steps"] / v["seconds"])
            self.assertTrue(0 < v["cpu_s"] <= v["seconds"] * 1.5, v)  # one thread (some slack for the clocks)
            self.assertAlmostEqual(v["steps_per_cpu_s"], v["steps"] / v["cpu_s"])

    def test_bad_env_and_bad_seconds(self):
        r = rl_actor("gym-speed", "gym:NoSuchEnv-v0", "--seconds", "0.1")
        self.assertEqual(r.returncode, 2)
        self.assertIn("NoSuchEnv-v0", r.stderr)
        for s in ("0", "nan", "1e9"):
            r = rl_actor("gym-speed", "gym:CartPole-v1", "--seconds", s)
            self.assertEqual(r.returncode, 2, s)
            self.assertIn("--seconds", r.stderr)


class BlasThreadsTest(unittest.TestCase):
    def test_one_thread_unless_the_user_chose(self):
        with mock.patch.dict(os.environ, {"MKL_NUM_THREADS": "3"}, clear=True):
            cli.one_blas_thread()
            self.assertEqual(
                {v: os.environ[v] for v in cli.BLAS_THREADS},
                {"OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "3", "OMP_NUM_THREADS": "1"},
            )


if __name__ == "__main__":
    unittest.main()
