//! Replays every fuzz corpus and crash regression (`testdata/fuzz/`) through the same reader
//! entry points the `cargo fuzz` targets call, so CI catches a reader that panics on any input
//! a fuzzer has found, without nightly or libFuzzer.

use bodykit_testdata::test_data;
use bodykit_tests::readers::READERS;

#[test]
fn every_corpus_and_regression_input_reads_or_errors() {
    for (name, read) in READERS {
        let mut inputs = 0;
        for kind in ["corpus", "regressions"] {
            let dir = test_data(&format!("fuzz/{kind}")).join(name);
            let Ok(entries) = std::fs::read_dir(&dir) else {
                assert_eq!(
                    kind,
                    "regressions",
                    "{name}: no corpus at {}",
                    dir.display()
                );
                continue;
            };
            for entry in entries {
                let path = entry.unwrap().path();
                let bytes = std::fs::read(&path).unwrap();
                let outcome = std::panic::catch_unwind(|| read(&bytes));
                assert!(outcome.is_ok(), "{name}: {} panics", path.display());
                inputs += 1;
            }
        }
        assert!(inputs >= 10, "{name}: only {inputs} corpus inputs");
    }
}
