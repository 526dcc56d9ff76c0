//! The recording format is pinned by files written before the writer was
//! last changed (the fuzz corpus): reading each and writing its header and
//! chunks again must give the same bytes. A file of the old format version 1
//! (fixed 74-byte records of at most 6 observations) is refused, clearly.

use protocol::recording::{RecordingReader, RecordingWriter};

#[test]
fn rewriting_an_old_recording_gives_the_same_bytes() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/fuzz/corpus/recording");
    let mut rewritten = 0;
    for name in ["two-chunks.tdat", "header-only.tdat"] {
        let path = std::path::Path::new(dir).join(name);
        let old = std::fs::read(&path).unwrap();
        let mut r = RecordingReader::from_bytes(&path, old.clone()).unwrap();
        let out = std::env::temp_dir().join(format!("pinned-{}-{name}", std::process::id()));
        let mut w = RecordingWriter::create(&out, r.header()).unwrap();
        while let Some(chunk) = r.next_chunk(false).unwrap() {
            w.append(&chunk).unwrap();
        }
        drop(w);
        assert!(r.damage().is_empty(), "{name}");
        let new = std::fs::read(&out).unwrap();
        std::fs::remove_file(&out).unwrap();
        assert_eq!(new, old, "{name}");
        rewritten += 1;
    }
    assert_eq!(rewritten, 2);
}

#[test]
fn a_version_1_recording_is_refused_by_name() {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/fuzz/corpus/recording/v1-two-chunks.tdat"));
    let err = RecordingReader::open(path).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(err.contains("v1-two-chunks.tdat: recording format version 1, this program reads version 2"), "{err}");
}
