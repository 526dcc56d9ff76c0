//! Every input the fuzzer (`protocol/fuzz`, `cargo +nightly fuzz run
//! recording`) found crashing the recording decoder, kept here: each must now
//! be read to an error or to its end, without a panic.

use protocol::recording::RecordingReader;

#[test]
fn inputs_that_once_crashed_the_decoder_are_read_safely() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fuzz-regressions");
    let mut seen = 0;
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let data = std::fs::read(entry.path()).unwrap();
        for skip_corrupt in [false, true] {
            if let Ok(mut reader) = RecordingReader::from_bytes(&entry.path(), data.clone()) {
                while let Ok(Some(_)) = reader.next_chunk(skip_corrupt) {}
            }
        }
        seen += 1;
    }
    assert!(seen >= 1, "no regression inputs in {dir}");
}
