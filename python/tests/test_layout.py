"""The message layouts and the layout hash against protocol/README.md."""

import ctypes
import unittest

from rl_actor import messages as m
from rl_actor import spec as s


def offsets(cls):
    return {name: getattr(cls, name).offset for name, _ in cls._fields_}


class LayoutTest(unittest.TestCase):
    def test_sizes_alignment_and_type_names(self):
        for cls, size, name in [
            (s.RawRunSpec, 176, "rl::RunSpec"),
            (m.TransitionWord, 8, "rl::TransitionWord"),
            (m.EpisodeResult, 24, "rl::EpisodeResult"),
            (m.WeightsHeader, 48, "rl::WeightsHeader"),
            (m.Credit, 24, "rl::Credit"),
            (m.Status, 64, "rl::Status"),
            (m.Control, 16, "rl::Control"),
        ]:
            self.assertEqual(ctypes.sizeof(cls), size, name)
            self.assertEqual(ctypes.alignment(cls), 8, name)
            self.assertEqual(cls.type_name(), name)

    def test_runspec_offsets(self):
        want = dict(version=0, algo=4, policy=5, activation=6, bias=7, env=8, obs_dim=72, n_actions=76, n_sizes=80,
                    head=81, actors=82, envs_per_actor=84, sizes=88, epsilon_ladder=148, batch=152, n_params=156, seed=160, layout_hash=168)
        self.assertEqual(offsets(s.RawRunSpec), want)

    def test_transition_offsets_for_every_observation_size(self):
        for d in [1, 2, 6, 100, 512, 1024]:
            dt = m.transition_dtype(d)
            want = dict(weights_version=0, reward=8, behaviour_prob=12, action=16, actor=20, env=22, obs_len=24,
                        flags=26, obs=32, next_obs=32 + 4 * d)
            self.assertEqual({n: dt.fields[n][1] for n in dt.names}, want, d)
            self.assertEqual(dt.itemsize, 32 + 8 * d, d)
            self.assertEqual(m.stride_words(d) * 8, dt.itemsize, d)

    def test_other_offsets(self):
        self.assertEqual(offsets(m.EpisodeResult), dict(ret=0, weights_version=8, length=16, actor=20, env=22))
        self.assertEqual(offsets(m.WeightsHeader), dict(version=0, sequence=8, published_ns=16, layout_hash=24,
                                                        n_params=32, epsilon=36, tau=40, algo=44, _pad=45))
        self.assertEqual(offsets(m.Credit), dict(allowance=0, min_sequence=8, consumed=16))
        self.assertEqual(offsets(m.Status), dict(elapsed_s=0, episodes=8, env_steps=16, updates=24, ema=32,
                                                 mean100=40, rejected=48, lag_avg=56))
        self.assertEqual(offsets(m.Control), dict(sequence=0, command=8, actor=12, _pad=14))

    def test_numpy_rows_land_at_the_ctypes_offsets(self):
        import numpy as np

        import struct

        d = 3
        rows = np.zeros(2, dtype=m.transition_dtype(d))
        rows[1]["weights_version"] = 0x0102030405060708
        rows[1]["obs"] = [1.5, 2.5, 3.5]
        rows[1]["next_obs"] = [-1.0, -2.0, -3.0]
        rows[1]["action"] = 2
        rows[1]["env"] = 7
        rows[1]["obs_len"] = d
        rows[1]["flags"] = 3
        b = rows.tobytes()[56:]  # the second transition: 32 + 8·3 bytes on
        self.assertEqual(len(b), 56)
        self.assertEqual(struct.unpack_from("<QffIHHHB5x", b), (0x0102030405060708, 0.0, 0.0, 2, 0, 7, 3, 3))
        self.assertEqual(struct.unpack_from("<6f", b, 32), (1.5, 2.5, 3.5, -1.0, -2.0, -3.0))


class LayoutHashTest(unittest.TestCase):
    def test_hash_by_hand(self):
        # [6, 256, 256, 3] without biases: the 48 bytes of 4, 6, 256, 256, 3, 0 as u64 LE, hashed byte
        # by byte with FNV-1a 64 written out here, independently of spec.layout_hash.
        data = b"".join(v.to_bytes(8, "little") for v in [4, 6, 256, 256, 3, 0])
        self.assertEqual(len(data), 48)
        want = 0xCBF29CE484222325
        for b in data:
            want ^= b
            want = (want * 0x100000001B3) % 2**64
        self.assertEqual(want, 0x0C35F801A89D4984)
        # The same literal is what the Rust learner publishes for DQN's network (an actor built
        # on this module accepted its spec in a real run).
        self.assertEqual(s.layout_hash([6, 256, 256, 3], False), 0x0C35F801A89D4984)

    def test_hash_known_value(self):
        # FNV-1a 64 of the empty string is the offset basis; of b"a" it is 0xaf63dc4c8601ec8c (the
        # published test vector); our encoding of [] with bias 0 is 16 zero bytes, computed here by hand.
        self.assertEqual(s.layout_hash([], False), _fnv(bytes(16)))
        self.assertEqual(_fnv(b"a"), 0xAF63DC4C8601EC8C)

    def test_bias_and_order_change_the_hash(self):
        self.assertNotEqual(s.layout_hash([6, 256, 256, 3], False), s.layout_hash([6, 256, 256, 3], True))
        self.assertNotEqual(s.layout_hash([6, 32, 3], False), s.layout_hash([3, 32, 6], False))

    def test_n_params(self):
        self.assertEqual(s.n_params([6, 256, 256, 3], False), 6 * 256 + 256 * 256 + 256 * 3)
        self.assertEqual(s.n_params([2, 4, 3], True), 2 * 4 + 4 + 4 * 3 + 3)


def _fnv(data: bytes) -> int:
    h = 0xCBF29CE484222325
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def good_spec(**over):
    raw = s.RawRunSpec()
    raw.version = 3
    raw.algo, raw.policy, raw.activation, raw.bias = 3, 1, 1, 0
    name = b"acrobot-v1"
    raw.env[: len(name)] = list(name)
    raw.obs_dim, raw.n_actions, raw.n_sizes, raw.head, raw.actors, raw.envs_per_actor = 6, 3, 4, 1, 2, 4
    for i, v in enumerate([6, 256, 256, 3]):
        raw.sizes[i] = v
    raw.batch, raw.seed = 16, 7
    raw.n_params = s.n_params([6, 256, 256, 3], False)
    raw.layout_hash = s.layout_hash([6, 256, 256, 3], False)
    for k, v in over.items():
        setattr(raw, k, v)
    return raw


class SpecDecodeTest(unittest.TestCase):
    def test_good_spec(self):
        spec = s.RunSpec.decode(good_spec())
        self.assertEqual((spec.env, spec.sizes, spec.algo_name, spec.envs_per_actor), ("acrobot-v1", (6, 256, 256, 3), "dqn", 4))
        self.assertEqual((spec.activation, s.RunSpec.decode(good_spec(activation=2)).activation), (1, 2))

    def test_the_ladder_gives_each_stream_its_exponent(self):
        # 2 actors x 4 envs, alpha 7: stream i = actor*4 + env of 8, exponent 1 + 7*i/7 (as the Rust test).
        spec = s.RunSpec.decode(good_spec(epsilon_ladder=7.0))
        self.assertEqual(spec.epsilon_exponents(0), [1.0, 2.0, 3.0, 4.0])
        self.assertEqual(spec.epsilon_exponents(1), [5.0, 6.0, 7.0, 8.0])
        self.assertEqual(s.RunSpec.decode(good_spec()).epsilon_exponents(1), [1.0] * 4)

    def test_faults_are_named(self):
        for over, words in [
            (dict(version=1), "version 1"),
            (dict(algo=99), "algorithm code 99"),
            (dict(layout_hash=1), "layout_hash"),
            (dict(n_params=5), "n_params 5"),
            (dict(obs_dim=5), "obs_dim = 5"),
            (dict(batch=0), "batch is 0"),
            (dict(n_sizes=1), "n_sizes 1"),
            (dict(head=3), "needs 4"),
            (dict(activation=3), "activation code 3"),
            (dict(version=2), "version 2"),
            (dict(epsilon_ladder=-1.0), "epsilon_ladder -1.0"),
            (dict(epsilon_ladder=3.0, policy=2), "softmax"),
        ]:
            with self.assertRaises(s.SpecError) as cm:
                s.RunSpec.decode(good_spec(**over))
            self.assertIn(words, str(cm.exception), over)

    def test_bad_name(self):
        raw = good_spec()
        raw.env[20] = ord("x")  # garbage after the NUL
        with self.assertRaises(s.SpecError):
            s.RunSpec.decode(raw)


if __name__ == "__main__":
    unittest.main()
