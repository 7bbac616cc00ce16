//! Unit tests of the archive reader and the cache-folder choice.

use std::ffi::OsString;
use std::io::Read;
use std::path::{Path, PathBuf};

use crate::archive::{decoder, scan};
use crate::cache::cache_dir_from;
use crate::{Error, files};

/// The decompressed archive (a ustar stream).
fn tar_bytes() -> Vec<u8> {
    let mut out = Vec::new();
    decoder().unwrap().read_to_end(&mut out).unwrap();
    out
}

/// Offset of the data of entry `name` in a ustar stream.
fn data_offset(tar: &[u8], name: &str) -> usize {
    (0..tar.len())
        .step_by(512)
        .find(|&o| tar[o..o + 100].starts_with(name.as_bytes()) && tar[o + name.len()] == 0)
        .unwrap()
        + 512
}

#[test]
fn checksum_list_names_exactly_the_archive_entries_in_order() {
    let mut names = Vec::new();
    scan(tar_bytes().as_slice(), None, |e, _| {
        names.push(e.name());
        Ok(())
    })
    .unwrap();
    let listed: Vec<&str> = files().iter().map(|e| e.name()).collect();
    assert_eq!(names, listed);
}

#[test]
fn a_flipped_byte_is_a_checksum_error_naming_the_file() {
    for name in [
        "ithor/objects/FloorPlan1.json",
        "ithor/layouts/FloorPlan215-layout.npy",
        "priors/mjolnir_v1_objects.txt",
    ] {
        let mut tar = tar_bytes();
        let at = data_offset(&tar, name) + 20;
        tar[at] ^= 0x01;
        let err = scan(tar.as_slice(), None, |_, _| Ok(())).unwrap_err();
        let expected = files().iter().find(|e| e.name() == name).unwrap();
        match &err {
            Error::Checksum {
                file,
                expected: want,
                actual,
            } => {
                assert_eq!(file, Path::new(name));
                assert_eq!(*want, expected.sha256_hex());
                assert_ne!(actual, want);
                assert_eq!(actual.len(), 64);
            }
            other => panic!("expected a checksum error for {name}, got {other:?}"),
        }
        let message = err.to_string();
        assert!(
            message.contains(name) && message.contains("SHA-256"),
            "{message}"
        );
        // Reading that one file alone sees it too; reading another one does not.
        let err = scan(tar.as_slice(), Some(name), |_, _| Ok(())).unwrap_err();
        assert!(matches!(err, Error::Checksum { .. }), "{err:?}");
        scan(
            tar.as_slice(),
            Some("ithor/assets/asset-database.json"),
            |_, _| Ok(()),
        )
        .unwrap();
    }
}

#[test]
fn a_truncated_archive_is_an_archive_error() {
    let tar = tar_bytes();
    let cut = &tar[..data_offset(&tar, "ithor/objects/FloorPlan2.json") + 100];
    let err = scan(cut, None, |_, _| Ok(())).unwrap_err();
    assert!(matches!(err, Error::Archive { .. }), "{err:?}");
}

#[test]
fn a_missing_entry_is_named() {
    // Cut the stream right after the first entry and end it properly.
    let tar = tar_bytes();
    let second = data_offset(&tar, "ithor/objects/FloorPlan2.json") - 512;
    let mut cut = tar[..second].to_vec();
    cut.extend_from_slice(&[0u8; 1024]);
    let err = scan(cut.as_slice(), None, |_, _| Ok(())).unwrap_err();
    match err {
        Error::Missing { file } => assert_eq!(file, "ithor/objects/FloorPlan2.json"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn cache_dir_follows_the_documented_order() {
    let env = |pairs: &'static [(&'static str, &'static str)]| {
        move |k: &str| {
            pairs
                .iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| OsString::from(v))
        }
    };
    let all = env(&[
        ("OBJNAV_CACHE_DIR", "/c/objnav-here"),
        ("XDG_CACHE_HOME", "/xdg"),
        ("HOME", "/home/u"),
    ]);
    assert_eq!(cache_dir_from(all), PathBuf::from("/c/objnav-here"));
    let xdg = env(&[
        ("OBJNAV_CACHE_DIR", ""),
        ("XDG_CACHE_HOME", "/xdg"),
        ("HOME", "/home/u"),
    ]);
    assert_eq!(cache_dir_from(xdg), PathBuf::from("/xdg/objnav"));
    let relative_xdg = env(&[("XDG_CACHE_HOME", "rel"), ("HOME", "/home/u")]);
    assert_eq!(
        cache_dir_from(relative_xdg),
        PathBuf::from("/home/u/.cache/objnav")
    );
    assert_eq!(
        cache_dir_from(env(&[])),
        std::env::temp_dir().join("objnav")
    );
}
