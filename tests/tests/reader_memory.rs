//! Every reader's peak heap stays within a small multiple of its input's size, whatever the
//! input claims: real files and their fuzz corpus, mutated where size fields live (overwritten
//! bytes, huge little- and big-endian integers, truncation). A global counting allocator
//! measures the peak; this binary holds one test so nothing else allocates meanwhile.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

use bodykit_testdata::test_data;
use bodykit_tests::readers::READERS;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

/// Peak heap per input byte each reader may use, beyond [`SLACK`]. The compact format's sparse
/// pose blend shapes expand to dense (see `bodykit_smpl::compact`); every other reader keeps
/// what it reads in at most a few copies. For npz the input's size is that of its members as
/// they inflate ([`content_len`]): a zip may legitimately hold 1000 times its size.
const FACTOR: &[(&str, usize)] = &[
    ("c3d", 16),
    ("pickle", 16),
    ("npz", 16),
    ("compact", 64),
    ("marker_layout", 64),
    ("camera_json", 64),
];
/// Fixed allowance for small tables and formatting, whatever the input's size.
const SLACK: usize = 4 << 20;

struct Counting;
static NOW: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            PEAK.fetch_max(
                NOW.fetch_add(layout.size(), Relaxed) + layout.size(),
                Relaxed,
            );
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, layout: Layout) {
        unsafe { System.dealloc(p, layout) };
        NOW.fetch_sub(layout.size(), Relaxed);
    }
    unsafe fn realloc(&self, p: *mut u8, layout: Layout, size: usize) -> *mut u8 {
        let q = unsafe { System.realloc(p, layout, size) };
        if !q.is_null() {
            // Old and new blocks may both be live while realloc copies.
            let before = NOW.fetch_add(size, Relaxed) + size;
            PEAK.fetch_max(before, Relaxed);
            NOW.fetch_sub(layout.size(), Relaxed);
        }
        q
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// The bytes a reader of `name` may be charged for: the input, or for npz the larger of the
/// input and what its members inflate to (zip's own reading, each member cut at 256 MB).
fn content_len(name: &str, bytes: &[u8]) -> usize {
    if name != "npz" {
        return bytes.len();
    }
    let Ok(mut zip) = zip::ZipArchive::new(std::io::Cursor::new(bytes)) else {
        return bytes.len();
    };
    let inflated: u64 = (0..zip.len())
        .filter_map(|i| {
            let entry = zip.by_index(i).ok()?;
            std::io::copy(
                &mut std::io::Read::take(entry, 1 << 28),
                &mut std::io::sink(),
            )
            .ok()
        })
        .sum();
    bytes.len().max(inflated as usize)
}

/// Heap bytes `read` holds at its peak beyond what was live before it.
fn peak_of(read: fn(&[u8]), bytes: &[u8]) -> usize {
    let base = NOW.load(Relaxed);
    PEAK.store(base, Relaxed);
    read(bytes);
    PEAK.load(Relaxed) - base
}

/// One change to an input: bytes at a position (a fraction of its length) overwritten with a
/// value of 1, 2, 4 or 8 bytes in either byte order, or the input cut there.
#[derive(Clone, Debug)]
enum Mutation {
    Write {
        at: f64,
        value: u64,
        width: usize,
        big_endian: bool,
    },
    Truncate {
        at: f64,
    },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let value = prop_oneof![
        any::<u64>(),
        Just(u64::MAX),
        Just(u32::MAX as u64),
        Just(1 << 31),
        Just(1 << 40),
        0u64..1 << 20
    ];
    prop_oneof![
        4 => (0.0..1.0f64, value, prop_oneof![Just(1usize), Just(2), Just(4), Just(8)], any::<bool>())
            .prop_map(|(at, value, width, big_endian)| Mutation::Write { at, value, width, big_endian }),
        1 => (0.0..1.0f64).prop_map(|at| Mutation::Truncate { at }),
    ]
}

fn apply(mut bytes: Vec<u8>, mutations: &[Mutation]) -> Vec<u8> {
    for m in mutations {
        match *m {
            Mutation::Write {
                at,
                value,
                width,
                big_endian,
            } => {
                let word = if big_endian {
                    value.to_be_bytes()
                } else {
                    value.to_le_bytes()
                };
                let start = ((at * bytes.len() as f64) as usize).min(bytes.len());
                let end = (start + width).min(bytes.len());
                let src = if big_endian {
                    &word[8 - width..]
                } else {
                    &word[..width]
                };
                bytes[start..end].copy_from_slice(&src[..end - start]);
            }
            Mutation::Truncate { at } => bytes.truncate((at * bytes.len() as f64) as usize),
        }
    }
    bytes
}

#[test]
fn peak_memory_is_a_small_multiple_of_the_input() {
    for (name, read) in READERS {
        let factor = FACTOR
            .iter()
            .find(|(n, _)| n == name)
            .expect("a factor per reader")
            .1;
        let dir = test_data("fuzz/corpus").join(name);
        let mut seeds: Vec<Vec<u8>> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| std::fs::read(e.unwrap().path()).unwrap())
            .collect();
        seeds.sort();
        let check = |bytes: &[u8]| {
            let content = content_len(name, bytes);
            let peak = peak_of(*read, bytes);
            let limit = factor * content + SLACK;
            prop_assert!(
                peak <= limit,
                "{name}: {} input bytes ({content} as read) peaked at {peak} heap bytes \
                 (limit {limit})",
                bytes.len()
            );
            Ok(())
        };
        for seed in &seeds {
            check(seed).unwrap();
        }
        let config = Config {
            cases: 256,
            failure_persistence: None,
            ..Config::default()
        };
        let rng = TestRng::deterministic_rng(RngAlgorithm::ChaCha);
        let mut runner = TestRunner::new_with_rng(config, rng);
        let strategy = (0..seeds.len(), prop::collection::vec(mutation(), 1..6));
        runner
            .run(&strategy, |(i, mutations)| {
                check(&apply(seeds[i].clone(), &mutations))
            })
            .unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}
