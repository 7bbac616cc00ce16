//! What a run's environments carry across episodes outside the model and the optimiser: the
//! `reference-code` reward's visited lists ([`reward_shaping::AnyMemory::visited_lists`]),
//! saved with each checkpoint as `carried.bin`, so that a resumed run's visited-state gate
//! remembers the states its workers had seen, as the unbroken run's would.
//!
//! The file is small and flat, so it has a format of its own rather than a serialisation
//! crate's: little-endian, a header line, then the nested counts and the keys.
//!
//! ```text
//! b"objnav-carried-v1\n"
//! u32 workers; per worker: u32 environments; per environment: u32 lists;
//! per list: u64 keys, then per key i32 x, i32 z, u8 rotation, i32 horizon (13 bytes)
//! ```

use std::path::Path;

use reward_shaping::StateKey;

use crate::io::write_atomic;
use crate::{Error, Result};

/// The file name inside a checkpoint folder.
pub const FILE: &str = "carried.bin";

const MAGIC: &[u8] = b"objnav-carried-v1\n";
const KEY_BYTES: usize = 13;

/// The visited lists of every worker's environments, `[worker][environment][list]`, each in
/// insertion order (a list's saved keys are a prefix of its later ones).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Carried {
    workers: Vec<Vec<Vec<Vec<StateKey>>>>,
}

impl Carried {
    /// From the nested lists, `[worker][environment][list]`.
    pub fn new(workers: Vec<Vec<Vec<Vec<StateKey>>>>) -> Self {
        Carried { workers }
    }

    /// Whether no list holds a key (then a checkpoint writes no file).
    pub fn is_empty(&self) -> bool {
        self.keys() == 0
    }

    /// The number of keys in all lists.
    pub fn keys(&self) -> usize {
        self.workers.iter().flatten().flatten().map(Vec::len).sum()
    }

    /// Worker `rank`'s lists, `[environment][list]`, if it saved any.
    pub fn worker(&self, rank: usize) -> Option<&[Vec<Vec<StateKey>>]> {
        self.workers.get(rank).map(Vec::as_slice)
    }

    /// Appends `new` (`[environment][list]`, the keys worker `rank`'s lists gained) to what
    /// the worker has, growing the nesting where it has less.
    pub fn append(&mut self, rank: usize, new: Vec<Vec<Vec<StateKey>>>) {
        if new.iter().flatten().all(Vec::is_empty) {
            return;
        }
        if self.workers.len() <= rank {
            self.workers.resize_with(rank + 1, Vec::new);
        }
        let envs = &mut self.workers[rank];
        if envs.len() < new.len() {
            envs.resize_with(new.len(), Vec::new);
        }
        for (lists, add) in envs.iter_mut().zip(new) {
            if lists.len() < add.len() {
                lists.resize_with(add.len(), Vec::new);
            }
            for (list, keys) in lists.iter_mut().zip(add) {
                list.extend(keys);
            }
        }
    }

    /// The file's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(MAGIC.len() + 4 + self.keys() * KEY_BYTES);
        out.extend_from_slice(MAGIC);
        let count = |out: &mut Vec<u8>, n: usize| {
            out.extend_from_slice(
                &u32::try_from(n)
                    .expect("fewer than 2³² parts")
                    .to_le_bytes(),
            );
        };
        count(&mut out, self.workers.len());
        for envs in &self.workers {
            count(&mut out, envs.len());
            for lists in envs {
                count(&mut out, lists.len());
                for list in lists {
                    out.extend_from_slice(&(list.len() as u64).to_le_bytes());
                    for k in list {
                        out.extend_from_slice(&k.x.to_le_bytes());
                        out.extend_from_slice(&k.z.to_le_bytes());
                        out.push(k.rotation);
                        out.extend_from_slice(&k.horizon.to_le_bytes());
                    }
                }
            }
        }
        out
    }

    /// Reads the file's bytes; `what` names the file in errors.
    ///
    /// # Errors
    /// [`Error::Checkpoint`] naming `what` and the reason: no header, cut short, a rotation
    /// outside `0..8`, bytes past the end.
    pub fn from_bytes(bytes: &[u8], what: &str) -> Result<Carried> {
        let bad = |reason: String| Error::Checkpoint(format!("{what}: {reason}"));
        let Some(body) = bytes.strip_prefix(MAGIC) else {
            return Err(bad(
                "not a file of carried visited lists (no objnav-carried-v1 header)".into(),
            ));
        };
        let mut r = Reader { bytes: body, at: 0 };
        let cut = |r: &Reader<'_>| {
            bad(format!(
                "cut short at byte {} of {}",
                MAGIC.len() + r.at,
                bytes.len()
            ))
        };
        let mut workers = Vec::new();
        for w in 0..r.u32().ok_or_else(|| cut(&r))? {
            let mut envs = Vec::new();
            for e in 0..r.u32().ok_or_else(|| cut(&r))? {
                let mut lists = Vec::new();
                for l in 0..r.u32().ok_or_else(|| cut(&r))? {
                    let n = r.u64().ok_or_else(|| cut(&r))?;
                    let n = usize::try_from(n)
                        .ok()
                        .filter(|n| n.checked_mul(KEY_BYTES).is_some_and(|b| b <= r.left()))
                        .ok_or_else(|| cut(&r))?;
                    let mut list = Vec::with_capacity(n);
                    for i in 0..n {
                        let key = r.key().ok_or_else(|| cut(&r))?;
                        if key.rotation >= 8 {
                            return Err(bad(format!(
                                "key {i} of list {l} (worker {w}, environment {e}) has \
                                 rotation {}, not in 0..8",
                                key.rotation
                            )));
                        }
                        list.push(key);
                    }
                    lists.push(list);
                }
                envs.push(lists);
            }
            workers.push(envs);
        }
        if r.left() > 0 {
            return Err(bad(format!("{} bytes past the end of the lists", r.left())));
        }
        Ok(Carried { workers })
    }

    /// Writes `dir/carried.bin` atomically.
    ///
    /// # Errors
    /// [`Error::Io`] naming the file.
    pub fn write(&self, dir: &Path) -> Result<()> {
        Ok(write_atomic(&dir.join(FILE), &self.to_bytes())?)
    }

    /// Reads `dir/carried.bin`; nothing carried when the file is absent (a checkpoint of a
    /// reward without visited lists, or of a version before them).
    ///
    /// # Errors
    /// [`Error::Io`] when the file exists but cannot be read; as [`Carried::from_bytes`].
    pub fn read(dir: &Path) -> Result<Carried> {
        let path = dir.join(FILE);
        match std::fs::read(&path) {
            Ok(bytes) => Carried::from_bytes(&bytes, &path.display().to_string()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Carried::default()),
            Err(e) => Err(Error::io(&path)(e)),
        }
    }
}

struct Reader<'b> {
    bytes: &'b [u8],
    at: usize,
}

impl Reader<'_> {
    fn left(&self) -> usize {
        self.bytes.len() - self.at
    }

    fn take<const N: usize>(&mut self) -> Option<[u8; N]> {
        let b = self.bytes.get(self.at..self.at + N)?.try_into().ok()?;
        self.at += N;
        Some(b)
    }

    fn u32(&mut self) -> Option<u32> {
        self.take().map(u32::from_le_bytes)
    }

    fn u64(&mut self) -> Option<u64> {
        self.take().map(u64::from_le_bytes)
    }

    fn key(&mut self) -> Option<StateKey> {
        let x = i32::from_le_bytes(self.take()?);
        let z = i32::from_le_bytes(self.take()?);
        let [rotation] = self.take()?;
        let horizon = i32::from_le_bytes(self.take()?);
        Some(StateKey {
            x,
            z,
            rotation,
            horizon,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn key(x: i32, z: i32, rotation: u8, horizon: i32) -> StateKey {
        StateKey {
            x,
            z,
            rotation,
            horizon,
        }
    }

    fn sample() -> Carried {
        Carried::new(vec![
            vec![
                vec![vec![key(-3, 4, 7, 30), key(0, 0, 0, -30)]],
                vec![vec![]],
            ],
            vec![],
            vec![vec![
                vec![key(i32::MIN, i32::MAX, 1, 60)],
                vec![key(1, 1, 1, 1)],
            ]],
        ])
    }

    #[test]
    fn appending_grows_the_nesting_and_keeps_the_order() {
        let mut c = Carried::default();
        assert!(c.is_empty() && c.worker(0).is_none());
        c.append(1, vec![vec![vec![]]]);
        assert!(c.worker(1).is_none(), "nothing new, nothing kept");
        c.append(1, vec![vec![], vec![vec![key(1, 2, 3, 0)]]]);
        c.append(
            1,
            vec![vec![], vec![vec![key(2, 2, 3, 0)], vec![key(9, 9, 0, 0)]]],
        );
        assert_eq!(c.keys(), 3);
        assert!(c.worker(0).unwrap().is_empty());
        assert_eq!(
            c.worker(1).unwrap(),
            &[
                vec![],
                vec![
                    vec![key(1, 2, 3, 0), key(2, 2, 3, 0)],
                    vec![key(9, 9, 0, 0)]
                ]
            ][..]
        );
    }

    #[test]
    fn files_round_trip_and_absent_files_carry_nothing() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(Carried::read(dir.path()).unwrap(), Carried::default());
        let c = sample();
        c.write(dir.path()).unwrap();
        assert_eq!(Carried::read(dir.path()).unwrap(), c);
        assert_eq!(
            c.to_bytes().len(),
            MAGIC.len() + 4 * 7 + 8 * 4 + 13 * c.keys()
        );
    }

    #[test]
    fn broken_files_are_refused_with_the_reason() {
        let bytes = sample().to_bytes();
        let err = |b: &[u8]| {
            Carried::from_bytes(b, "ckpt/carried.bin")
                .unwrap_err()
                .to_string()
        };
        let e = err(b"objnav-carried-v2\n\0\0\0\0");
        assert!(
            e.contains("ckpt/carried.bin") && e.contains("header"),
            "{e}"
        );
        for cut in [MAGIC.len(), MAGIC.len() + 3, bytes.len() - 1] {
            let e = err(&bytes[..cut]);
            assert!(e.contains("cut short"), "{cut}: {e}");
        }
        let mut long = bytes.clone();
        long.push(0);
        assert!(err(&long).contains("1 bytes past the end"));
        // The first key's rotation byte: header, workers, envs, lists, keys, x, z.
        let mut rotated = bytes.clone();
        rotated[MAGIC.len() + 4 + 4 + 4 + 8 + 8] = 8;
        let e = err(&rotated);
        assert!(e.contains("rotation 8") && e.contains("worker 0"), "{e}");
        // A count far past the file's end allocates nothing and is "cut short".
        let mut huge = MAGIC.to_vec();
        for n in [1u32, 1, 1] {
            huge.extend_from_slice(&n.to_le_bytes());
        }
        huge.extend_from_slice(&u64::MAX.to_le_bytes());
        assert!(err(&huge).contains("cut short"));
    }

    proptest! {
        #[test]
        fn any_lists_round_trip(workers in proptest::collection::vec(
            proptest::collection::vec(
                proptest::collection::vec(
                    proptest::collection::vec(
                        (any::<i32>(), any::<i32>(), 0u8..8, any::<i32>())
                            .prop_map(|(x, z, r, h)| key(x, z, r, h)),
                        0..20),
                    0..3),
                0..4),
            0..3)) {
            let c = Carried::new(workers);
            let back = Carried::from_bytes(&c.to_bytes(), "t").unwrap();
            prop_assert_eq!(back, c);
        }
    }
}
