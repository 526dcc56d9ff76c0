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
        let mut transitions = 0usize;
        while let Ok(Some(chunk)) = reader.next_chunk(skip_corrupt) {
            transitions += chunk.len();
        }
        // A record takes 74 bytes: no chunk may decode more than the input holds.
        assert!(transitions * 74 <= data.len());
    }
});
