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
                                                "n_actions": 2, "max_episode_steps": 500, "observations": None,
                                                "actions": None})

    def test_builtin_name_maps_to_its_twin(self):
        r = describe("acrobot-v1")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(json.loads(r.stdout)["gym_id"], "Acrobot-v1")

    def test_unknown_id(self):
        r = describe("gym:NoSuchEnv-v0")
        self.assertEqual(r.returncode, 2)
        self.assertIn("NoSuchEnv-v0", r.stderr)

    def test_continuous_actions_need_bins(self):
        r = describe("gym:Pendulum-v1")
        self.assertEqual(r.returncode, 2)
        self.assertIn("is continuous: give its name the option action-bins=K (gym:Pendulum-v1,action-bins=5)",
                      r.stderr)
        r = describe("gym:Pendulum-v1,action-bins=5")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(json.loads(r.stdout), {"env": "gym:Pendulum-v1,action-bins=5", "gym_id": "Pendulum-v1",
                                                "obs_dim": 3, "n_actions": 5, "max_episode_steps": 200,
                                                "observations": None,
                                                "actions": "Box(-2.0, 2.0, (1,), float32) as 5 values per dimension"})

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
        self.assertEqual(json.loads(r.stdout)["observations"], "Discrete(16) flattened")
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


class ActionSpaceTest(unittest.TestCase):
    """Every action space is played as one index; the env gets the action the table says."""

    @classmethod
    def setUpClass(cls):
        import tests.wide_env  # noqa: F401 registers the *Acts-v0 envs

    def played(self, name, indices):
        from tests.wide_env import Acts

        env, _, n = envs.make(name)
        env.reset(seed=0)
        Acts.got = []
        for a in indices:
            env.step(np.int64(a))
        env.close()
        return n, Acts.got

    def test_a_box_plays_k_values_per_dimension_last_changing_fastest(self):
        n, got = self.played("gym:BoxActs-v0,action-bins=3", [0, 1, 3, 8])
        self.assertEqual(n, 9)
        self.assertEqual([a.tolist() for a in got], [[-1, 0], [-1, 5], [0, 0], [1, 10]])
        self.assertEqual({a.dtype for a in got}, {np.dtype(np.float32)})

    def test_pendulum_torques_end_exactly_at_its_bounds(self):
        env, _, n = envs.make("gym:Pendulum-v1,action-bins=4")
        self.assertEqual(n, 4)
        self.assertEqual(env.table.ravel().tolist(), np.array([-2, -2 / 3, 2 / 3, 2], np.float32).tolist())
        env.close()

    def test_multi_discrete_and_multi_binary_are_one_joint_index(self):
        n, got = self.played("gym:MultiActs-v0", [0, 1, 2, 5])
        self.assertEqual(n, 6)
        self.assertEqual([a.tolist() for a in got], [[1, -1], [1, 0], [2, -1], [3, 0]])
        n, got = self.played("gym:BinaryActs-v0", [0, 1, 6, 7])
        self.assertEqual(n, 8)
        self.assertEqual([a.tolist() for a in got], [[0, 0, 0], [0, 0, 1], [1, 1, 0], [1, 1, 1]])

    def test_tuple_and_dict_actions_are_one_joint_index_over_their_parts(self):
        n, got = self.played("gym:TupleActs-v0", [0, 1, 5])
        self.assertEqual(n, 6)
        self.assertEqual([tuple(int(x) for x in a) for a in got], [(0, 1), (0, 2), (1, 3)])
        self.assertTrue(all(isinstance(a, tuple) and isinstance(a[0], np.int64) for a in got), got)
        # A Dict's parts in its (sorted) key order, move then torque; its Box binned.
        n, got = self.played("gym:DictActs-v0,action-bins=3", [0, 4, 8])
        self.assertEqual(n, 9)
        self.assertEqual([(int(a["move"]), a["torque"].tolist()) for a in got], [(0, [-1.0]), (1, [0.0]), (2, [1.0])])
        self.assertEqual({a["torque"].dtype for a in got}, {np.dtype(np.float32)})
        self.assertEqual(
            envs.describe("gym:TupleActs-v0")["actions"],
            "Tuple(Discrete(2), Discrete(3, start=1)) as one joint index",
        )
        self.assertTrue(
            envs.describe("gym:DictActs-v0,action-bins=3")["actions"].endswith(
                "as one joint index, a Box as 3 values per dimension"
            )
        )
        # The actions an env is given cannot change the table.
        env, _, _ = envs.make("gym:DictActs-v0,action-bins=3")
        with self.assertRaises(ValueError):
            env.action(1)["torque"][0] = 5.0
        env.close()

    def test_a_discrete_space_not_from_zero_is_shifted(self):
        n, got = self.played("gym:StartActs-v0", [0, 2])
        self.assertEqual((n, [int(a) for a in got]), (3, [-1, 1]))
        self.assertEqual(envs.describe("gym:StartActs-v0")["actions"], "Discrete(3, start=-1) shifted by -1")
        self.assertEqual(envs.describe("gym:MultiActs-v0")["actions"],
                         "MultiDiscrete([3 2], start=[ 1 -1]) as one joint index")
        env, _, _ = envs.make("gym:CartPole-v1")
        self.assertFalse(hasattr(env, "table"), "a Discrete space from 0 is played as it is")
        env.close()

    def test_what_cannot_be_played_is_refused(self):
        for name, words in [
            ("gym:UnboundedActs-v0,action-bins=3", "has an unbounded side"),
            ("gym:IntBoxActs-v0,action-bins=3", "a Box of int64 values"),
            ("gym:SequenceActs-v0", "action space Sequence(Discrete(2), stack=False) cannot be played as one index"),
            ("gym:DictActs-v0", "action space Box(-1.0, 1.0, (1,), float32) is continuous: give its name"),
            ("gym:TupleActs-v0,action-bins=3", "action-bins does nothing"),
            ("gym:HugeTupleActs-v0", "is 512 actions; a run may have 1 to 256"),
            ("gym:HugeActs-v0", "is 272 actions; a run may have 1 to 256"),
            ("gym:BoxActs-v0,action-bins=17", "is 289 actions"),
            ("gym:MultiActs-v0,action-bins=3", "action-bins does nothing"),
            ("gym:BoxActs-v0,action-bins=2,action-bins=3", "action-bins is given twice"),
            ("gym:BoxActs-v0,action-bins=1", "expected a whole number of at least 2"),
            ("gym:BoxActs-v0,", "option '' is not action-bins=K or KEY=VALUE"),
            ("gym:BoxActs-v0,no-such=1", "option 'no-such=1' is not action-bins=K or KEY=VALUE"),
            ("gym:BoxActs-v0,bins=3", "cannot make 'BoxActs-v0' with {'bins': 3}: "),
            ("gym:FrozenLake-v1,is_slippery=false,is_slippery=true", "is_slippery is given twice"),
        ]:
            with self.assertRaises(envs.EnvError, msg=name) as e:
                envs.make(name)
            self.assertIn(words, str(e.exception), name)
            self.assertTrue(str(e.exception).startswith(name), str(e.exception))


class KeywordOptionTest(unittest.TestCase):
    """``gym:<Id>,KEY=VALUE`` reaches ``gymnasium.make`` as a keyword argument."""

    def test_values_are_read_as_json_or_else_text(self):
        self.assertEqual(envs.option_value("false"), False)
        self.assertEqual(envs.option_value("3"), 3)
        self.assertEqual(envs.option_value("0.5"), 0.5)
        self.assertEqual(envs.option_value("null"), None)
        self.assertEqual(envs.option_value('"4"'), "4")
        self.assertEqual(envs.option_value("8x8"), "8x8")

    def test_frozen_lake_is_made_with_its_map_and_without_slipping(self):
        gid, bins, kwargs = envs.split_name("gym:FrozenLake-v1,map_name=8x8,is_slippery=false")
        self.assertEqual((gid, bins, kwargs), ("FrozenLake-v1", None, {"map_name": "8x8", "is_slippery": False}))
        env, obs_dim, n = envs.make("gym:FrozenLake-v1,map_name=8x8,is_slippery=false")
        self.assertEqual((obs_dim, n), (64, 4))
        env.reset(seed=0)
        # Without slipping, "right" (2) from the start always lands one cell to the right.
        for _ in range(5):
            obs, *_ = env.step(np.int64(2))
        self.assertEqual(int(np.argmax(obs)), 5)
        env.close()
        r = describe("gym:FrozenLake-v1,map_name=8x8")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(json.loads(r.stdout)["gym_id"], "FrozenLake-v1")
        self.assertEqual(json.loads(r.stdout)["obs_dim"], 64)

    def test_text_that_starts_as_json_must_be_json(self):
        with self.assertRaises(ValueError):
            envs.option_value("[1")
        with self.assertRaises(envs.EnvError) as e:
            envs.split_name("gym:FrozenLake-v1,is_slippery=[1")
        self.assertIn("gym:FrozenLake-v1,is_slippery=[1: is_slippery=[1: not JSON: ", str(e.exception))
        self.assertEqual(envs.option_value("[1, 2]"), [1, 2])

    def test_an_argument_that_breaks_the_env_fails_in_describe(self):
        r = describe('gym:Pendulum-v1,action-bins=5,g="x"')
        self.assertEqual(r.returncode, 2)
        self.assertIn('gym:Pendulum-v1,action-bins=5,g="x": a step with action 0 raised TypeError', r.stderr)
        self.assertNotIn("Traceback", r.stderr)

    def test_what_an_env_raises_in_a_step_is_named(self):
        import tests.wide_env  # noqa: F401 registers RaisesAt2-v0

        s = envs.EnvSet("gym:RaisesAt2-v0", 2, 1, 2, 0, 0)
        out = (np.zeros((2, 1), np.float32), np.zeros(2), np.zeros(2, np.uint8))
        s.step(np.zeros(2, np.int64), *out)
        with self.assertRaises(envs.EnvError) as e:
            s.step(np.ones(2, np.int64), *out)
        self.assertEqual(str(e.exception),
                         "gym:RaisesAt2-v0 (environment 0): its step with action 1 raised RuntimeError: boom at step 2")
        s.close()

    def test_an_argument_the_env_does_not_take_is_named(self):
        with self.assertRaises(envs.EnvError) as e:
            envs.make("gym:CartPole-v1,no_such_arg=1")
        self.assertIn("gym:CartPole-v1,no_such_arg=1: Gymnasium cannot make 'CartPole-v1' with {'no_such_arg': 1}",
                      str(e.exception))
        self.assertIn("no_such_arg", str(e.exception).split(":", 2)[2])
