//! Where the tests' data files are (the committed `testdata/` and the sets `scripts/deps`
//! fetches): one function, [`test_data`], so a missing file fails with the command providing it.

use std::path::{Path, PathBuf};

/// Top-level names that `scripts/deps` fetches into the cache folder instead of the repository
/// holding them (see `testdata/README.md`).
const FETCHED: &[&str] = &["makehuman"];

/// The repository root (this crate is `crates/testdata`).
fn repository() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

/// The cache folder `scripts/deps` fetches into: `$BODYKIT_DATA`, else `<repository>/.cache`.
pub fn cache_dir() -> PathBuf {
    std::env::var_os("BODYKIT_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| repository().join(".cache"))
}

/// The path of test data `name` (a `/`-separated path such as `mocap/cmu_85_02.c3d`): under
/// `testdata/` in the repository, or for the fetched sets (`makehuman/...`) in [`cache_dir`].
///
/// # Panics
/// When the file is not there, naming it and the command that provides it: a fetched set counts
/// as there only once `scripts/deps` has verified all of it (its `<set>.sha256` list is written).
pub fn test_data(name: &str) -> PathBuf {
    let set = name.split('/').next().unwrap_or(name);
    if FETCHED.contains(&set) {
        let cache = cache_dir();
        let verified = cache.join(format!("{set}.sha256"));
        let path = cache.join(name);
        let missing = if verified.is_file() { &path } else { &verified };
        assert!(
            missing.exists(),
            "test data `{name}` is not there ({} is missing): run `scripts/deps` to fetch and \
             verify it (BODYKIT_DATA picks another cache folder)",
            missing.display(),
        );
        path
    } else {
        let path = repository().join("testdata").join(name);
        assert!(
            path.exists(),
            "test data `{name}` is missing ({}): it is committed in testdata/; restore it with \
             `git checkout -- testdata`",
            path.display()
        );
        path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn committed_files_resolve_under_testdata() {
        let path = test_data("mocap/SHA256SUMS");
        assert!(path.ends_with("testdata/mocap/SHA256SUMS"));
        assert!(path.is_file());
    }

    #[test]
    #[should_panic(expected = "restore it with `git checkout -- testdata`")]
    fn a_missing_committed_file_names_the_command() {
        test_data("mocap/no_such_file.c3d");
    }

    #[test]
    #[should_panic(expected = "run `scripts/deps`")]
    fn a_missing_fetched_file_names_the_command() {
        test_data("makehuman/no_such_file");
    }
}
