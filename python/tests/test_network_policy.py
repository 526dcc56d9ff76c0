"""The network forward pass and the behaviour policies against hand computations."""

import math
import unittest

import numpy as np

from rl_actor.network import Mlp
from rl_actor.policy import epsilon_greedy, softmax, softmax_probs


class NetworkTest(unittest.TestCase):
    def test_forward_by_hand_column_major_with_bias(self):
        # sizes [2, 2, 1] with biases. Layer 0: W (2 out x 2 in) column-major: the out weights of input 0, then
        # of input 1: W[0][0]=1, W[1][0]=2, W[0][1]=3, W[1][1]=4; b = [0.5, -10]. Layer 1: W = [1, -1] (1 out x 2 in),
        # b = [0.25].
        p = np.array([1, 2, 3, 4, 0.5, -10, 1, -1, 0.25], dtype=np.float32)
        net = Mlp([2, 2, 1], bias=True)
        net.load(p)
        x = np.array([[1.0, 1.0], [2.0, -1.0]], dtype=np.float32)
        # Row 0: h = relu([1*1+3*1+0.5, 2*1+4*1-10]) = relu([4.5, -4]) = [4.5, 0]; y = 4.5 - 0 + 0.25 = 4.75
        # Row 1: h = relu([2-3+0.5, 4-4-10]) = relu([-0.5, -10]) = [0, 0]; y = 0.25
        y = net.forward(x)
        self.assertEqual(y.dtype, np.float32)
        np.testing.assert_allclose(y, [[4.75], [0.25]])

    def test_tanh_hidden_layers_by_hand(self):
        # The network above with tanh (code 2): row 0, h = tanh([4.5, -4]); y = tanh 4.5 - tanh(-4) + 0.25.
        p = np.array([1, 2, 3, 4, 0.5, -10, 1, -1, 0.25], dtype=np.float32)
        net = Mlp([2, 2, 1], bias=True, activation=2)
        net.load(p)
        y = net.forward(np.array([[1.0, 1.0]], dtype=np.float32))
        np.testing.assert_allclose(y, [[math.tanh(4.5) - math.tanh(-4.0) + 0.25]], rtol=1e-6)
        with self.assertRaises(ValueError):
            Mlp([2, 2, 1], bias=True, activation=3)

    def test_forward_without_bias_output_is_linear(self):
        net = Mlp([1, 1, 1], bias=False)
        net.load(np.array([2.0, -3.0], dtype=np.float32))
        np.testing.assert_allclose(net.forward(np.array([[1.0], [-1.0]], dtype=np.float32)), [[-6.0], [0.0]])

    def test_wrong_length_is_refused(self):
        net = Mlp([2, 3], bias=False)
        with self.assertRaises(ValueError):
            net.load(np.zeros(7, dtype=np.float32))


class PolicyTest(unittest.TestCase):
    def test_epsilon_greedy_probabilities_and_ties(self):
        rng = np.random.default_rng(1)
        x = np.array([[1.0, 3.0, 3.0], [0.0, 0.0, 0.0]], dtype=np.float32)
        a, p = epsilon_greedy(x, 0.0, rng)
        self.assertEqual(a.tolist(), [1, 0])  # lowest index among ties
        np.testing.assert_allclose(p, [1.0, 1.0])
        counts = np.zeros(3)
        for _ in range(3000):
            a, p = epsilon_greedy(x[:1], 0.3, rng)
            counts[a[0]] += 1
            want = 1 - 0.3 + 0.1 if a[0] == 1 else 0.1
            self.assertAlmostEqual(float(p[0]), want, places=6)
        np.testing.assert_allclose(counts / 3000, [0.1, 0.8, 0.1], atol=0.03)

    def test_epsilon_greedy_with_one_epsilon_per_row(self):
        # The ε ladder: row 0 explores with ε = 0.5, row 1 never (ε = 0).
        rng = np.random.default_rng(3)
        x = np.array([[1.0, 3.0, 0.0], [1.0, 3.0, 0.0]], dtype=np.float32)
        eps = np.array([0.5, 0.0], dtype=np.float32)
        off = 0
        for _ in range(3000):
            a, p = epsilon_greedy(x, eps, rng)
            self.assertEqual((int(a[1]), float(p[1])), (1, 1.0))
            want = 1 - 0.5 + 0.5 / 3 if a[0] == 1 else 0.5 / 3
            self.assertAlmostEqual(float(p[0]), want, places=6)
            off += a[0] != 1
        self.assertAlmostEqual(off / 3000, 1 / 3, delta=0.03)

    def test_softmax_probabilities_by_hand(self):
        x = np.array([[0.0, math.log(2.0), math.log(5.0)]], dtype=np.float64)
        np.testing.assert_allclose(softmax_probs(x, 1.0), [[1 / 8, 2 / 8, 5 / 8]])
        # τ = 2 halves the logits: weights 1, √2, √5.
        w = np.array([1.0, math.sqrt(2.0), math.sqrt(5.0)])
        np.testing.assert_allclose(softmax_probs(x, 2.0), [w / w.sum()])

    def test_softmax_draws_follow_pi_and_report_it(self):
        rng = np.random.default_rng(2)
        x = np.array([[0.0, math.log(3.0)]] * 4000, dtype=np.float32)
        a, p = softmax(x, 1.0, rng)
        self.assertAlmostEqual(float((a == 1).mean()), 0.75, delta=0.03)
        np.testing.assert_allclose(p, np.where(a == 1, 0.75, 0.25), rtol=1e-6)


if __name__ == "__main__":
    unittest.main()
