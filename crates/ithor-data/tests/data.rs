//! The public API on the real archive: every file decodes and checks, the 120 scenes are all
//! there, and materialized folders are reused, repaired and safe to race on.

use std::collections::BTreeSet;
use std::fs;
use std::path::Path;
use std::sync::Arc;

use ithor_data::{Error, files, materialize, read, read_all, verify};

/// Every iTHOR scene number: kitchens, living rooms, bedrooms, bathrooms.
fn scenes() -> impl Iterator<Item = u32> {
    [0, 200, 300, 400]
        .into_iter()
        .flat_map(|base| base + 1..=base + 30)
}

#[test]
fn every_file_decodes_and_matches_its_checksum() {
    let all = read_all().unwrap();
    assert_eq!(all.len(), files().len());
    for ((name, bytes), entry) in all.iter().zip(files()) {
        assert_eq!(*name, entry.name());
        assert!(!bytes.is_empty(), "{name} is empty");
    }
    let total: usize = all.iter().map(|(_, b)| b.len()).sum();
    assert!(total > 20_000_000, "{total} bytes");
}

#[test]
fn all_120_scenes_have_objects_and_a_layout() {
    let names: BTreeSet<&str> = files().iter().map(|e| e.name()).collect();
    let mut n = 0;
    for s in scenes() {
        assert!(
            names.contains(format!("ithor/objects/FloorPlan{s}.json").as_str()),
            "{s}"
        );
        assert!(
            names.contains(format!("ithor/layouts/FloorPlan{s}-layout.npy").as_str()),
            "{s}"
        );
        n += 1;
    }
    assert_eq!(n, 120);
    for f in [
        "ithor/assets/asset-database.json",
        "priors/c2p_prob_ithor_v3_objectgoalnav_abc023b.json",
        "priors/mjolnir_glove_thorv1_300.json",
        "priors/mjolnir_v1_adjacency.json",
        "priors/mjolnir_v1_objects.txt",
        "priors/savn_gcn_glove_map300d_83.json",
    ] {
        assert!(names.contains(f), "{f}");
    }
    // Nothing else but the licences.
    let others: Vec<&str> = names
        .iter()
        .copied()
        .filter(|n| !n.starts_with("ithor/") && !n.starts_with("priors/"))
        .collect();
    assert!(
        others.iter().all(|n| n.starts_with("licenses/LICENSE-")),
        "{others:?}"
    );
    assert_eq!(names.len(), 120 * 2 + 1 + 5 + others.len());
}

#[test]
fn read_gives_one_file_and_names_unknown_ones() {
    let layout = read("ithor/layouts/FloorPlan1-layout.npy").unwrap();
    assert!(layout.starts_with(b"\x93NUMPY"));
    let objects = read("ithor/objects/FloorPlan430.json").unwrap();
    assert!(objects.starts_with(b"{") || objects.starts_with(b"["));
    match read("ithor/objects/FloorPlan999.json") {
        Err(Error::UnknownFile { name }) => assert_eq!(name, "ithor/objects/FloorPlan999.json"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn packed_licences_are_the_crate_licences() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("licenses");
    let mut on_disk: Vec<String> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    on_disk.sort();
    let packed: Vec<&str> = files()
        .iter()
        .filter_map(|e| e.name().strip_prefix("licenses/"))
        .collect();
    assert_eq!(packed, on_disk);
    for name in packed {
        let bytes = read(&format!("licenses/{name}")).unwrap();
        assert_eq!(bytes, fs::read(dir.join(name)).unwrap(), "{name}");
    }
}

#[test]
fn materialize_lays_out_a_data_root_and_reuses_it() {
    let cache = tempfile::tempdir().unwrap();
    let root = materialize(cache.path()).unwrap();
    assert_eq!(root, cache.path().join(ithor_data::archive_id()));
    for s in scenes() {
        assert!(
            root.join(format!("ithor/objects/FloorPlan{s}.json"))
                .is_file()
        );
        assert!(
            root.join(format!("ithor/layouts/FloorPlan{s}-layout.npy"))
                .is_file()
        );
    }
    assert!(root.join("ithor/assets/asset-database.json").is_file());
    assert!(root.join("priors/mjolnir_v1_objects.txt").is_file());
    verify(&root).unwrap();

    // A marker survives a second call: the folder is reused, not rewritten.
    fs::write(root.join("marker"), b"kept").unwrap();
    assert_eq!(materialize(cache.path()).unwrap(), root);
    assert_eq!(fs::read(root.join("marker")).unwrap(), b"kept");
    // Nothing but the data folder is left in the cache.
    assert_eq!(fs::read_dir(cache.path()).unwrap().count(), 1);
}

#[test]
fn a_damaged_folder_is_reported_and_rewritten() {
    let cache = tempfile::tempdir().unwrap();
    let root = materialize(cache.path()).unwrap();
    let victim = root.join("ithor/objects/FloorPlan7.json");
    let mut bytes = fs::read(&victim).unwrap();
    bytes[100] ^= 0x20;
    fs::write(&victim, &bytes).unwrap();
    match verify(&root) {
        Err(Error::Checksum {
            file,
            expected,
            actual,
        }) => {
            assert_eq!(file, victim);
            assert_ne!(expected, actual);
        }
        other => panic!("{other:?}"),
    }
    bytes[100] ^= 0x20;
    fs::write(&victim, &bytes).unwrap();
    verify(&root).unwrap();
    let gone = root.join("priors/mjolnir_v1_adjacency.json");
    fs::remove_file(&gone).unwrap();
    match verify(&root) {
        Err(Error::Io { path, .. }) => assert_eq!(path, gone),
        other => panic!("{other:?}"),
    }

    assert_eq!(materialize(cache.path()).unwrap(), root);
    verify(&root).unwrap();
    assert_eq!(fs::read_dir(cache.path()).unwrap().count(), 1);
}

#[test]
fn concurrent_first_use_is_safe() {
    // Six threads race on one cache folder, two more fill folders of their own.
    let shared = Arc::new(tempfile::tempdir().unwrap());
    let own: Vec<_> = (0..2).map(|_| tempfile::tempdir().unwrap()).collect();
    let roots: Vec<_> = std::thread::scope(|s| {
        let racing: Vec<_> = (0..6)
            .map(|_| {
                let shared = Arc::clone(&shared);
                s.spawn(move || materialize(shared.path()).unwrap())
            })
            .collect();
        let alone: Vec<_> = own
            .iter()
            .map(|d| s.spawn(move || (d.path().to_owned(), materialize(d.path()).unwrap())))
            .collect();
        let racing: Vec<_> = racing.into_iter().map(|h| h.join().unwrap()).collect();
        for h in alone {
            let (dir, root) = h.join().unwrap();
            assert_eq!(root, dir.join(ithor_data::archive_id()));
            verify(&root).unwrap();
        }
        racing
    });
    let first = &roots[0];
    assert!(roots.iter().all(|r| r == first));
    verify(first).unwrap();
    // The losers' temporary folders are gone.
    assert_eq!(fs::read_dir(shared.path()).unwrap().count(), 1);
}
