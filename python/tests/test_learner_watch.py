"""An actor gives up once its run has had no learner alive for --learner-timeout (a learner killed without a
STOP), a live learner (or the bridge standing for one) keeps it waiting, and an index already alive is refused."""

import gc
import os
import shutil
import time
import unittest

from rl_actor import actor


class LearnerWatchTest(unittest.TestCase):
    def setUp(self):
        self.run = f"t{os.getpid()}-watch"
        self.looks = actor.LOOK_EVERY_S
        actor.LOOK_EVERY_S = 0.0
        self.a = actor.Actor(actor.Options(run=self.run, index=0, learner_timeout=0.2))

    def tearDown(self):
        actor.LOOK_EVERY_S = self.looks
        self.a = None
        gc.collect()
        for name in os.listdir("/dev/shm"):
            if name.startswith(f"rl_{self.run}_"):
                os.remove(os.path.join("/dev/shm", name))
        shutil.rmtree(actor.run_root(self.run), ignore_errors=True)

    def node(self, name: str):
        iox2 = self.a.iox2
        return iox2.NodeBuilder.new().name(iox2.NodeName.new(name)).config(self.a.cfg).create(iox2.ServiceType.Ipc)

    def test_no_learner_for_the_timeout_ends_the_actor(self):
        self.a.check_learner()  # the first look finds none
        time.sleep(0.25)
        with self.assertRaises(actor.ActorError) as caught:
            self.a.check_learner()
        self.assertIn(f"run '{self.run}' has had no learner for", str(caught.exception))

    def test_a_live_learner_or_bridge_keeps_it_waiting(self):
        for name in ("learner", "bridge-away"):
            self.a.gone_since = None
            standing = self.node(name)
            self.a.check_learner()
            time.sleep(0.25)
            self.a.check_learner()
            self.assertIsNone(self.a.gone_since, name)
            standing = None  # noqa: F841
            gc.collect()

    def test_a_second_actor_of_an_index_is_refused(self):
        self.a.check_index_free()
        twin = self.node("actor-0")
        with self.assertRaises(actor.ActorError) as caught:
            self.a.check_index_free()
        self.assertIn("has another actor with --index 0 alive", str(caught.exception))
        del twin


if __name__ == "__main__":
    unittest.main()
