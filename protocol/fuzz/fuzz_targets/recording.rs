//! Fuzz the recording decoder: any bytes, read with and without
//! `skip_corrupt`, must give chunks or errors, never a panic, a hang or an
//! allocation out of proportion to the input.

#![no_main]

use libfuzzer_sys::fuzz_target;
use protocol::recording::RecordingReader;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    for skip_corrupt in [false, true] {
        let Ok(mut reader) = RecordingReader::from_bytes(Path::new("fuzz.tdat"), data.to_vec()) else { return };
        let mut words = 0usize;
        while let Ok(Some(chunk)) = reader.next_chunk(skip_corrupt) {
            assert!(protocol::Batch::new(&chunk, reader.obs_dim()).is_ok(), "a chunk of whole transitions");
            words += chunk.len();
        }
        // A word is 8 bytes of a chunk: no chunk may decode more than the input holds.
        assert!(words * 8 <= data.len());
    }
});
