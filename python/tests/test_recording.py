"""The recording writer: the header's bytes by hand, chunks framed with their
length and CRC, and a name never reused (the Rust reader's side is in
tests/tests/gym.rs, which inspects and learns from a Python actor's file)."""

import os
import struct
import tempfile
import unittest
import zlib

from rl_actor.messages import transition_dtype
from rl_actor.recording import Recording, header_body, recording_path


class RecordingTest(unittest.TestCase):
    def test_the_header_is_bincode_with_fixed_width_integers(self):
        body = header_body("gym:X-v0", 4, 2, "dqn", 7, 3, 1000)
        expected = (
            struct.pack("<Q", 8) + b"gym:X-v0" + struct.pack("<HH", 4, 2)
            + struct.pack("<Q", 3) + b"dqn" + struct.pack("<Q", 7) + struct.pack("<H", 3) + struct.pack("<Q", 1000)
        )
        self.assertEqual(body, expected)

    def test_a_file_given_as_the_directory_is_refused_by_name(self):
        with tempfile.TemporaryDirectory() as d:
            file = os.path.join(d, "file")
            open(file, "wb").close()
            with self.assertRaisesRegex(NotADirectoryError, "not a directory"):
                Recording(file, 0, "gym:X-v0", 4, 2, "dqn", 7)
            deep = os.path.join(d, "a", "b")
            Recording(deep, 0, "gym:X-v0", 4, 2, "dqn", 7).close()
            self.assertTrue(os.path.isfile(os.path.join(deep, "actor-0.tdat")))

    def test_chunks_carry_their_length_and_crc_and_names_are_never_reused(self):
        with tempfile.TemporaryDirectory() as d:
            first = Recording(d, 2, "gym:X-v0", 4, 2, "dqn", 7)
            self.assertEqual(first.stride, transition_dtype(4).itemsize)
            batch = os.urandom(3 * first.stride)
            first.append(batch)
            with self.assertRaises(ValueError):
                first.append(batch[:-1])
            first.close()
            self.assertEqual(first.transitions, 3)
            data = open(first.path, "rb").read()
            self.assertEqual(data[:8], b"RLTDAT" + struct.pack("<H", 2))
            (h_len, h_crc) = struct.unpack_from("<II", data, 8)
            h_body = data[16 : 16 + h_len]
            self.assertEqual(zlib.crc32(h_body), h_crc)
            chunk = data[16 + h_len :]
            self.assertEqual(chunk[:4], b"CHNK")
            (c_len, c_crc) = struct.unpack_from("<II", chunk, 4)
            self.assertEqual((c_len, zlib.crc32(chunk[12:]), chunk[12:]), (len(batch), c_crc, batch))
            self.assertEqual(os.path.basename(first.path), "actor-2.tdat")
            second = Recording(d, 2, "gym:X-v0", 4, 2, "dqn", 7)
            second.close()
            self.assertEqual(os.path.basename(second.path), "actor-2.1.tdat")
            self.assertEqual(os.path.basename(recording_path(d, 2)), "actor-2.2.tdat")
            os.symlink(os.path.join(d, "nowhere", "x"), os.path.join(d, "actor-2.2.tdat"))
            self.assertEqual(os.path.basename(recording_path(d, 2)), "actor-2.3.tdat", "a link to nowhere holds its name")


if __name__ == "__main__":
    unittest.main()
