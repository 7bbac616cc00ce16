//! The embedded archive: its checksum list, the zstd decoder and a minimal ustar reader.

use std::io::{self, Read};
use std::path::PathBuf;
use std::sync::OnceLock;

use sha2::{Digest, Sha256};

use crate::{Error, Result};

/// The packed files: a ustar archive compressed with zstd, written by `pack.py`.
static ARCHIVE: &[u8] = include_bytes!("../data/ithor-data.tar.zst");
/// `sha256  name` for every packed file, in archive order (`sha256sum -c` format).
static SHA256SUMS: &str = include_str!("../data/SHA256SUMS");

/// Largest entry the reader accepts; the largest packed file is about 1.5 MB, so anything
/// bigger is a broken header, not data.
const MAX_ENTRY: u64 = 64 << 20;

/// One packed file: its name (a relative path with `/`) and its SHA-256.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Entry {
    name: &'static str,
    sha256: [u8; 32],
}

impl Entry {
    /// The file's path relative to the data root, with `/` separators, e.g.
    /// `ithor/objects/FloorPlan1.json`.
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// The file's SHA-256.
    pub fn sha256(&self) -> &[u8; 32] {
        &self.sha256
    }

    /// The file's SHA-256 as 64 lowercase hex digits, as in `SHA256SUMS`.
    pub fn sha256_hex(&self) -> String {
        hex(&self.sha256)
    }

    /// Checks `bytes` against the digest, naming `file` in the error.
    pub(crate) fn check(&self, file: impl Into<PathBuf>, bytes: &[u8]) -> Result<()> {
        let actual: [u8; 32] = Sha256::digest(bytes).into();
        if actual == self.sha256 {
            Ok(())
        } else {
            Err(Error::Checksum {
                file: file.into(),
                expected: self.sha256_hex(),
                actual: hex(&actual),
            })
        }
    }
}

/// Every packed file, in archive order.
///
/// The list is the checksum list committed beside the archive; the crate's tests check that it
/// names exactly the archive's entries.
pub fn files() -> &'static [Entry] {
    static FILES: OnceLock<Vec<Entry>> = OnceLock::new();
    FILES.get_or_init(|| {
        parse_sums(SHA256SUMS).expect("the embedded SHA256SUMS is well formed (checked by tests)")
    })
}

/// The compressed archive itself, as committed (`data/ithor-data.tar.zst`).
pub fn archive() -> &'static [u8] {
    ARCHIVE
}

/// The archive's identity: the first 16 hex digits of its SHA-256. It names the folder that
/// [`materialize`](crate::materialize) writes, so a changed archive never reuses an old folder.
pub fn archive_id() -> &'static str {
    static ID: OnceLock<String> = OnceLock::new();
    ID.get_or_init(|| {
        let mut h = hex(&Sha256::digest(ARCHIVE));
        h.truncate(16);
        h
    })
}

/// Decompresses the one file `name` in memory and checks its SHA-256.
///
/// Only that file is hashed, but the decoder holds back its whole window (the archive is packed
/// with one window over all of it), so each call costs about one full decode of the archive
/// (see the crate docs for timings); prefer [`read_all`] or [`materialize`](crate::materialize)
/// to read many files.
///
/// # Errors
/// [`Error::UnknownFile`] if `name` is not packed, [`Error::Checksum`] (naming the file) if its
/// bytes are not the listed ones, [`Error::Archive`] if the archive cannot be decoded.
pub fn read(name: &str) -> Result<Vec<u8>> {
    if !files().iter().any(|e| e.name == name) {
        return Err(Error::UnknownFile {
            name: name.to_owned(),
        });
    }
    let mut found = None;
    scan(decoder()?, Some(name), |_, bytes| {
        found = Some(bytes);
        Ok(())
    })?;
    found.ok_or_else(|| Error::Missing {
        file: name.to_owned(),
    })
}

/// Decompresses every packed file in memory, each checked against its SHA-256, in archive order.
///
/// # Errors
/// [`Error::Checksum`] naming the first file whose bytes differ, [`Error::Missing`] or
/// [`Error::Unlisted`] if the archive and its list disagree, [`Error::Archive`] if the archive
/// cannot be decoded.
pub fn read_all() -> Result<Vec<(&'static str, Vec<u8>)>> {
    let mut out = Vec::with_capacity(files().len());
    scan(decoder()?, None, |e, bytes| {
        out.push((e.name, bytes));
        Ok(())
    })?;
    Ok(out)
}

/// A reader of the decompressed archive (a ustar stream).
pub(crate) fn decoder() -> Result<impl Read> {
    ruzstd::decoding::StreamingDecoder::new(ARCHIVE).map_err(|e| Error::Archive {
        message: e.to_string(),
    })
}

/// Walks a ustar stream, checking each entry against the list and handing it to `sink`.
///
/// With `only`, entries of other names are skipped unchecked and the walk stops after `only`.
/// Without it, every entry must be listed and every listed file present.
pub(crate) fn scan(
    mut tar: impl Read,
    only: Option<&str>,
    mut sink: impl FnMut(&'static Entry, Vec<u8>) -> Result<()>,
) -> Result<()> {
    let list = files();
    let mut seen = vec![false; list.len()];
    let mut header = [0u8; 512];
    loop {
        tar.read_exact(&mut header).map_err(broken)?;
        if header.iter().all(|&b| b == 0) {
            break;
        }
        let (name, size) = parse_header(&header)?;
        let padded = size.div_ceil(512) * 512;
        let wanted = only.is_none_or(|o| o == name);
        if !wanted {
            io::copy(&mut (&mut tar).take(padded), &mut io::sink()).map_err(broken)?;
            continue;
        }
        let Some(i) = list.iter().position(|e| e.name == name) else {
            return Err(Error::Unlisted { file: name });
        };
        let mut bytes = Vec::with_capacity(usize::try_from(size).unwrap_or(0));
        (&mut tar)
            .take(size)
            .read_to_end(&mut bytes)
            .map_err(broken)?;
        if bytes.len() as u64 != size {
            return Err(Error::Archive {
                message: format!("{name}: truncated ({} of {size} bytes)", bytes.len()),
            });
        }
        io::copy(&mut (&mut tar).take(padded - size), &mut io::sink()).map_err(broken)?;
        let entry = &list[i];
        entry.check(name, &bytes)?;
        seen[i] = true;
        sink(entry, bytes)?;
        if only.is_some() {
            return Ok(());
        }
    }
    if only.is_none()
        && let Some(i) = seen.iter().position(|s| !s)
    {
        return Err(Error::Missing {
            file: list[i].name.to_owned(),
        });
    }
    Ok(())
}

fn broken(e: io::Error) -> Error {
    Error::Archive {
        message: e.to_string(),
    }
}

/// Name and size of a ustar header for a regular file.
fn parse_header(h: &[u8; 512]) -> Result<(String, u64)> {
    let field = |r: std::ops::Range<usize>| {
        let f = &h[r];
        let end = f.iter().position(|&b| b == 0).unwrap_or(f.len());
        String::from_utf8_lossy(&f[..end]).into_owned()
    };
    let bad = |what: String| Error::Archive { message: what };
    let mut name = field(0..100);
    if &h[257..262] == b"ustar" {
        let prefix = field(345..500);
        if !prefix.is_empty() {
            name = format!("{prefix}/{name}");
        }
    }
    if !matches!(h[156], b'0' | 0) {
        return Err(bad(format!(
            "{name}: not a regular file (type {:?})",
            h[156] as char
        )));
    }
    let size_field = field(124..136);
    let size = u64::from_str_radix(size_field.trim(), 8)
        .map_err(|_| bad(format!("{name}: bad size field {size_field:?}")))?;
    if size > MAX_ENTRY {
        return Err(bad(format!("{name}: implausible size {size}")));
    }
    Ok((name, size))
}

/// Parses `sha256  name` lines.
fn parse_sums(text: &'static str) -> std::result::Result<Vec<Entry>, String> {
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|line| {
            let (digest, name) = line
                .split_once("  ")
                .ok_or_else(|| format!("not `sha256  name`: {line:?}"))?;
            let mut sha256 = [0u8; 32];
            if digest.len() != 64 {
                return Err(format!("not a SHA-256: {digest:?}"));
            }
            for (i, b) in sha256.iter_mut().enumerate() {
                *b = u8::from_str_radix(&digest[2 * i..2 * i + 2], 16)
                    .map_err(|_| format!("not a SHA-256: {digest:?}"))?;
            }
            Ok(Entry { name, sha256 })
        })
        .collect()
}

pub(crate) fn hex(bytes: &[u8]) -> String {
    use std::fmt::Write as _;
    bytes
        .iter()
        .fold(String::with_capacity(2 * bytes.len()), |mut s, b| {
            let _ = write!(s, "{b:02x}");
            s
        })
}
