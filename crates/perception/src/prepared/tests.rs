//! Tests of prepared scenes: the round trip, agreement with direct observation, typed
//! rejection of damaged, stale and unreadable files, progress reports, the format's limits.

use proptest::prelude::*;
use scene_core::{ObjectType, Progress, Scene, Silent, StateId};

use crate::testutil::box_scene;
use crate::vocab::Vocabulary;
use crate::*;

fn small(res: u32) -> PerceptionConfig {
    PerceptionConfig::with_resolution(res)
}

/// Builds a prepared scene from the tiny test room at 16 px.
fn tiny_prepared() -> (Scene, Vocabulary, PerceptionConfig, PreparedScene) {
    let scene = box_scene(&[
        ((0.0, 1.0, 1.5), (0.5, 0.5, 0.5), 0.0),
        ((1.5, 0.5, -1.0), (0.4, 1.0, 0.4), 20.0),
    ]);
    let vocab = Vocabulary::from_names(["Box", "Apple"]).unwrap();
    let cfg = small(16);
    let p = PreparedScene::build(&scene, &vocab, &cfg).unwrap();
    (scene, vocab, cfg, p)
}

#[test]
fn prepared_scenes_round_trip_and_match_direct_observation() {
    let (scene, vocab, cfg, p) = tiny_prepared();
    assert_eq!(p.len(), scene.grid.len() * 16);
    let back = PreparedScene::from_bytes(&p.to_bytes()).unwrap();
    assert_eq!(back, p);
    let sensor = Sensor::new(&scene, &vocab, &cfg).unwrap();
    let mut s = Scratch::default();
    let mut o = ObservationBuf::default();
    for id in [0u32, 7, 100, p.len() as u32 - 1] {
        let pose = cfg.nav.pose(&p.graph().state(StateId(id)));
        sensor.observe(&pose, u64::from(id), &mut s, &mut o);
        let v = p.observation(StateId(id));
        assert_eq!(v.detections, &o.detections[..]);
        assert_eq!(v.visible, &o.visible[..]);
        assert_eq!(v.semantic, &o.semantic[..]);
        assert_eq!(v.context, &o.context[..]);
    }
    // Goal states are exactly the states where some Box is visible.
    let goals = p.goal_states(ObjectType::Box);
    assert!(!goals.is_empty());
    for s in 0..p.len() as u32 {
        let id = StateId(s);
        assert_eq!(
            goals.binary_search(&id).is_ok(),
            p.type_visible(id, ObjectType::Box)
        );
    }
    assert_eq!(p.visible_objects().filter(|i| *i != scene.floor).count(), 2);
    let d = p.graph().distances_to(goals.iter().copied());
    assert_eq!(d.actions(goals[0]), Some(0));
}

#[test]
fn corrupted_truncated_and_stale_files_are_rejected_and_rebuilt() {
    let (scene, vocab, cfg, p) = tiny_prepared();
    let bytes = p.to_bytes();
    let mut flipped = bytes.clone();
    let last = flipped.len() - 1;
    flipped[last] ^= 0x40;
    assert!(
        PreparedScene::from_bytes(&flipped)
            .unwrap_err()
            .to_string()
            .contains("checksum")
    );
    assert!(PreparedScene::from_bytes(&bytes[..bytes.len() - 3]).is_err());
    assert!(PreparedScene::from_bytes(&bytes[..10]).is_err());
    let mut version = bytes.clone();
    version[8] = 99;
    assert!(
        PreparedScene::from_bytes(&version)
            .unwrap_err()
            .to_string()
            .contains("version")
    );
    let mut magic = bytes.clone();
    magic[0] = b'X';
    assert!(PreparedScene::from_bytes(&magic).is_err());

    let dir = tempfile::tempdir().unwrap();
    let (a, how) = PreparedScene::load_or_build(dir.path(), &scene, &vocab, &cfg, &Silent).unwrap();
    assert_eq!(how, Provenance::BuiltMissing);
    let (b, how) = PreparedScene::load_or_build(dir.path(), &scene, &vocab, &cfg, &Silent).unwrap();
    assert_eq!(how, Provenance::Loaded);
    assert_eq!(a, b);
    let path = dir.path().join(PreparedScene::file_name(&scene.name, &cfg));
    let mut on_disk = std::fs::read(&path).unwrap();
    let mid = on_disk.len() / 2;
    on_disk[mid] ^= 1;
    std::fs::write(&path, &on_disk).unwrap();
    let (c, how) = PreparedScene::load_or_build(dir.path(), &scene, &vocab, &cfg, &Silent).unwrap();
    assert!(
        matches!(how, Provenance::Rebuilt(ref why) if why.contains("checksum")),
        "{how:?}"
    );
    assert_eq!(c, a);
    // Stale: the scene data changed (an object moved), or the vocabulary did.
    let mut moved = scene.clone();
    moved.objects[1].aabb.center.x += 0.01;
    let e = PreparedScene::read_checked(&path, &moved, &vocab, &cfg).unwrap_err();
    assert!(e.to_string().contains("scene data"), "{e}");
    assert!(
        matches!(
            e,
            Error::Prepared {
                reason: PrepIssue::Mismatch {
                    field: Fingerprint::Scene
                },
                ..
            }
        ),
        "{e:?}"
    );
    let other_vocab = Vocabulary::from_names(["Box"]).unwrap();
    assert!(PreparedScene::read_checked(&path, &scene, &other_vocab, &cfg).is_err());
    assert!(matches!(
        PreparedScene::read_checked(&path, &scene, &other_vocab, &cfg),
        Err(Error::Prepared {
            reason: PrepIssue::Mismatch {
                field: Fingerprint::Vocabulary
            },
            ..
        })
    ));
    let (_, how) = PreparedScene::load_or_build(dir.path(), &moved, &vocab, &cfg, &Silent).unwrap();
    assert!(matches!(how, Provenance::Rebuilt(_)));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Whatever single byte of a prepared file is damaged (header, fingerprints, checksum or
    /// payload), reading it fails, so `load_or_build` rebuilds instead of using it; and a
    /// damaged byte after the version field reads as corruption, not as a stale file.
    #[test]
    fn any_damaged_byte_of_a_prepared_file_is_detected(pos in any::<prop::sample::Index>(), flip in 1u8..=255) {
        static TINY: std::sync::OnceLock<(Scene, Vocabulary, PerceptionConfig, Vec<u8>)> = std::sync::OnceLock::new();
        let (scene, vocab, cfg, bytes) = TINY.get_or_init(|| {
            let (scene, vocab, cfg, p) = tiny_prepared();
            let bytes = p.to_bytes();
            (scene, vocab, cfg, bytes)
        });
        let mut bad = bytes.clone();
        let i = pos.index(bad.len());
        bad[i] ^= flip;
        let want = Fingerprints::of(scene, vocab, cfg);
        let read = PreparedScene::from_bytes(&bad);
        let usable = read.as_ref().is_ok_and(|p| p.fingerprints() == want);
        prop_assert!(!usable, "byte {} of {} flipped by {:#04x} went unnoticed", i, bad.len(), flip);
        prop_assert!(read.is_err(), "byte {} of {}: parsed, rejected only as stale", i, bad.len());
    }
}

/// A file whose checksum holds but whose content does not fit the scene (another node count
/// under the right fingerprints) is rejected by `read_checked` and rebuilt by
/// `load_or_build`, never served; huge counts in an intact file are errors before anything
/// is allocated.
#[test]
fn counts_behind_a_valid_checksum_are_checked_against_the_scene() {
    let (scene, vocab, cfg, p) = tiny_prepared();
    let three = Vocabulary::from_names(["Box", "Apple", "Mug"]).unwrap();
    let mut other = PreparedScene::build(&scene, &three, &cfg).unwrap();
    other.fingerprints = p.fingerprints;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(PreparedScene::file_name(&scene.name, &cfg));
    other.write(&path).unwrap();
    PreparedScene::read(&path).expect("intact as a file");
    let e = PreparedScene::read_checked(&path, &scene, &vocab, &cfg).unwrap_err();
    assert!(
        e.to_string()
            .contains("nodes: the file holds 3, the scene needs 2"),
        "{e}"
    );
    let (q, how) = PreparedScene::load_or_build(dir.path(), &scene, &vocab, &cfg, &Silent).unwrap();
    assert!(
        matches!(how, Provenance::Rebuilt(ref why) if why.contains("nodes")),
        "{how:?}"
    );
    assert_eq!(q, p);

    // Each count of the preamble set to u32::MAX in turn, the checksum made valid again.
    let bytes = p.to_bytes();
    let start = super::format::reseal(&mut bytes.clone());
    let name_end = start + 4 + p.scene.len();
    let config_len = u32::from_le_bytes(bytes[name_end..name_end + 4].try_into().unwrap());
    let nodes_at = name_end + 4 + config_len as usize;
    for (at, what) in [(nodes_at, "nodes"), (nodes_at + 4, "objects")] {
        let mut bad = bytes.clone();
        bad[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        super::format::reseal(&mut bad);
        let e = PreparedScene::from_bytes(&bad).unwrap_err().to_string();
        assert!(e.contains(what), "{what}: {e}");
        std::fs::write(&path, &bad).unwrap();
        let e = PreparedScene::read_checked(&path, &scene, &vocab, &cfg).unwrap_err();
        assert!(e.to_string().contains(what), "{what}: {e}");
    }
}

#[test]
fn vocabularies_too_large_for_the_file_format_are_refused() {
    let names: Vec<String> = (0..=MAX_NODES).map(|i| format!("Node{i}")).collect();
    let vocab = Vocabulary::from_names(names.iter().map(String::as_str)).unwrap();
    let scene = box_scene(&[]);
    let e = PreparedScene::build(&scene, &vocab, &small(16)).unwrap_err();
    assert!(
        matches!(e, Error::Config(ref m) if m.contains("too large")),
        "{e}"
    );
    let ok: Vec<String> = (0..MAX_NODES).map(|i| format!("Node{i}")).collect();
    let vocab = Vocabulary::from_names(ok.iter().map(String::as_str)).unwrap();
    let p = PreparedScene::build(&scene, &vocab, &small(7)).unwrap();
    assert_eq!(PreparedScene::from_bytes(&p.to_bytes()).unwrap(), p);
}

#[test]
fn each_kind_of_damage_has_its_own_issue() {
    let (_, _, _, p) = tiny_prepared();
    let bytes = p.to_bytes();
    let issue = |b: &[u8]| PreparedScene::from_bytes(b).unwrap_err();
    assert_eq!(issue(&bytes[..10]), PrepIssue::TruncatedHeader { len: 10 });
    let mut magic = bytes.clone();
    magic[0] = b'X';
    assert_eq!(issue(&magic), PrepIssue::BadMagic);
    let mut version = bytes.clone();
    version[8] = 99;
    assert_eq!(issue(&version), PrepIssue::Version { found: 99 });
    let short = &bytes[..bytes.len() - 3];
    assert!(matches!(issue(short), PrepIssue::Length { found, expected }
        if found + 3 == expected));
    let mut flipped = bytes.clone();
    let last = flipped.len() - 1;
    flipped[last] ^= 0x40;
    assert_eq!(issue(&flipped), PrepIssue::Checksum);
    // The messages are the ones the files were always rejected with.
    assert_eq!(
        PrepIssue::Checksum.to_string(),
        "checksum mismatch (corrupted file)"
    );
    assert_eq!(
        PrepIssue::Mismatch {
            field: Fingerprint::Config
        }
        .to_string(),
        "stale: made from other perception settings"
    );
}

/// A file that exists but cannot be read is rebuilt, and the reason says it could not be
/// read; a missing file is simply built.
#[test]
fn unreadable_files_are_rebuilt_with_the_reason_shown() {
    let path = std::path::PathBuf::from("x.prep");
    let denied = Error::Io {
        path: path.clone(),
        source: std::io::Error::new(std::io::ErrorKind::PermissionDenied, "denied"),
    };
    let how = super::rejection(denied).unwrap();
    assert!(
        matches!(how, Provenance::Rebuilt(ref why) if why.contains("cannot be read: denied") && why.contains("x.prep")),
        "{how:?}"
    );
    let missing = Error::Io {
        path,
        source: std::io::Error::from(std::io::ErrorKind::NotFound),
    };
    assert_eq!(super::rejection(missing).unwrap(), Provenance::BuiltMissing);
    assert!(super::rejection(Error::Config("x".into())).is_err());
    // Through the file system: a folder where the file should be cannot be read as one.
    let (scene, vocab, cfg, _) = tiny_prepared();
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join(PreparedScene::file_name(&scene.name, &cfg))).unwrap();
    let e = PreparedScene::read_checked(
        &dir.path().join(PreparedScene::file_name(&scene.name, &cfg)),
        &scene,
        &vocab,
        &cfg,
    )
    .unwrap_err();
    assert!(matches!(e, Error::Io { .. }), "{e:?}");
}

/// Building and loading both advance the caller's progress by the scene's state count, with
/// the scene's name.
#[test]
fn progress_counts_every_state_whether_built_or_loaded() {
    use std::sync::Mutex;
    use std::sync::atomic::{AtomicU64, Ordering};
    #[derive(Default)]
    struct Count(AtomicU64, Mutex<Vec<String>>);
    impl Progress for Count {
        fn advance(&self, n: u64, item: &str) {
            self.0.fetch_add(n, Ordering::Relaxed);
            let mut items = self.1.lock().unwrap();
            if !items.iter().any(|i| i == item) {
                items.push(item.to_owned());
            }
        }
    }
    let (scene, vocab, cfg, p) = tiny_prepared();
    let dir = tempfile::tempdir().unwrap();
    for want in [Provenance::BuiltMissing, Provenance::Loaded] {
        let count = Count::default();
        let (q, how) =
            PreparedScene::load_or_build(dir.path(), &scene, &vocab, &cfg, &count).unwrap();
        assert_eq!(how, want);
        assert_eq!(q, p);
        assert_eq!(count.0.load(Ordering::Relaxed), p.len() as u64);
        assert_eq!(*count.1.lock().unwrap(), vec![scene.name.clone()]);
    }
}

/// Golden prepared files: the FNV-1a digest of the whole file (header, fingerprints and every
/// state's semantic map, cell depths, context, detections and visible ids) of a small real
/// kitchen (432 states, counters with things on them) at 64 px (whole tiles only) and at the
/// default 300 px (a short last tile column and row), both minted from the files the per-ray
/// renderer wrote before tiles were traced together: any change to what a prepared state
/// holds changes them. If a change is intended,
/// measure what it changes over all 120 scenes (`docs/PERFORMANCE.md`, Perception), then
/// re-mint with `cargo test -p perception --release golden_prepared -- --nocapture`.
#[test]
fn golden_prepared_files() {
    let data =
        scene_core::DataDir::new(ithor_data::shipped().expect("the shipped data")).expect("data");
    let vocab = Vocabulary::load(&data).expect("the vocabulary");
    for (name, res, want) in [
        ("FloorPlan25", 64, 0xff89_fcbe_0568_e9a6u64),
        ("FloorPlan25", 300, 0x2ada_8f68_3c79_6d66),
    ] {
        let scene = data
            .load_scene(name.parse().expect("a scene name"))
            .expect("the scene");
        let p = PreparedScene::build(&scene, &vocab, &small(res)).expect("prepares");
        let mut h = hash::Fnv::new();
        h.write(&p.to_bytes());
        eprintln!(
            "golden prepared digest of {name} at {res} px: {:#018x}",
            h.finish()
        );
        assert_eq!(
            h.finish(),
            want,
            "{name} at {res} px: see the test's doc to re-mint"
        );
    }
}
