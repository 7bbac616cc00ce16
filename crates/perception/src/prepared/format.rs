//! The prepared-scene file: serialising and parsing (the layout is in the parent module's
//! documentation).

use scene_core::{Grid, GridPoint, ObjectType, Scene, StateGraph, StateId};

use super::builder::Builder;
use super::{FORMAT_VERSION, Fingerprints, MAX_NODES, PreparedScene};
use crate::PerceptionConfig;
use crate::error::PrepIssue;
use crate::observation::{CELLS, CONTEXT_COLS, Detection, Observation};
use crate::sensor::ObservationBuf;

const MAGIC: &[u8; 8] = b"OBJNAVPS";
const HEADER_LEN: usize = 8 + 4 + 8 + 8 + 8 + 8 + 4;

impl PreparedScene {
    /// The serialised file.
    ///
    /// # Panics
    /// Never: the settings always serialise, and [`PreparedScene::build`] refuses
    /// vocabularies too large for the format's 16-bit counts.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut p = Writer::default();
        p.str(&self.scene);
        p.str(&serde_json::to_string(&self.config).expect("the config serialises"));
        p.u32(self.nodes as u32);
        p.u32(self.object_types.len() as u32);
        for (t, id) in self.object_types.iter().zip(&self.object_ids) {
            p.u8(t.index() as u8);
            p.str(id);
        }
        let grid = self.graph.grid();
        p.f32(grid.step());
        p.u32(grid.len() as u32);
        for pt in grid.points() {
            p.i32(pt.x);
            p.i32(pt.z);
        }
        p.u32(self.len() as u32);
        for s in 0..self.len() {
            p.state(&self.observation(StateId(s as u32)), self.nodes);
        }
        let payload = p.0;
        let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&self.fingerprints.scene.to_le_bytes());
        out.extend_from_slice(&self.fingerprints.config.to_le_bytes());
        out.extend_from_slice(&self.fingerprints.vocab.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        let crc = checksum(&out[MAGIC.len()..], &payload);
        out.extend_from_slice(&crc.to_le_bytes());
        out.extend_from_slice(&payload);
        out
    }

    /// Parses a serialised file.
    ///
    /// # Errors
    /// A [`PrepIssue`] saying what is wrong: [`PrepIssue::TruncatedHeader`],
    /// [`PrepIssue::BadMagic`], [`PrepIssue::Version`], [`PrepIssue::Length`],
    /// [`PrepIssue::Checksum`], then, for a payload that does not parse,
    /// [`PrepIssue::Truncated`] or [`PrepIssue::Malformed`]. (Fingerprints are not checked
    /// here; see [`PreparedScene::read_checked`].)
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, PrepIssue> {
        Self::parse(bytes, None)
    }

    /// [`PreparedScene::from_bytes`], and with `expect`, the file's fingerprints and then its
    /// preamble (scene name, settings, node count, objects, grid) checked against the scene at
    /// hand before any state is read or any array sized by the file is allocated: a file
    /// whose checksum holds but whose counts do not fit the scene is rejected, never served.
    pub(super) fn parse(bytes: &[u8], expect: Option<&Expected<'_>>) -> Result<Self, PrepIssue> {
        let (fingerprints, payload) = split_header(bytes)?;
        if let Some(e) = expect {
            fingerprints
                .mismatch(&e.fingerprints)
                .map_err(|field| PrepIssue::Mismatch { field })?;
        }
        let mut r = Reader(payload);
        let (mut b, n_states) = read_preamble(&mut r, expect)?;
        let mut o = ObservationBuf::default();
        for _ in 0..n_states {
            r.state(&b, &mut o)?;
            b.push(&o);
        }
        if !r.0.is_empty() {
            return Err(malformed(format!("{} trailing bytes", r.0.len())));
        }
        Ok(b.finish(fingerprints))
    }
}

/// Checks the header (magic, version, length, checksum) and returns the fingerprints it
/// records and the payload.
fn split_header(bytes: &[u8]) -> Result<(Fingerprints, &[u8]), PrepIssue> {
    if bytes.len() < HEADER_LEN {
        return Err(PrepIssue::TruncatedHeader { len: bytes.len() });
    }
    if &bytes[..8] != MAGIC {
        return Err(PrepIssue::BadMagic);
    }
    let mut h = Reader(&bytes[8..HEADER_LEN]);
    let version = h.u32()?;
    if version != FORMAT_VERSION {
        return Err(PrepIssue::Version { found: version });
    }
    let fingerprints = Fingerprints {
        scene: h.u64()?,
        config: h.u64()?,
        vocab: h.u64()?,
    };
    let len = h.u64()?;
    let crc = h.u32()?;
    let payload = &bytes[HEADER_LEN..];
    if payload.len() as u64 != len {
        return Err(PrepIssue::Length {
            found: payload.len() as u64,
            expected: len,
        });
    }
    if checksum(&bytes[MAGIC.len()..HEADER_LEN - 4], payload) != crc {
        return Err(PrepIssue::Checksum);
    }
    Ok((fingerprints, payload))
}

/// What a prepared file must hold to serve one scene, vocabulary and settings.
pub(super) struct Expected<'a> {
    pub(super) scene: &'a Scene,
    pub(super) nodes: usize,
    pub(super) config: &'a PerceptionConfig,
    pub(super) fingerprints: Fingerprints,
}

/// The fewest bytes a state's record takes: three empty lists' counts, the semantic count
/// and the 49 cell depths.
const MIN_STATE_BYTES: usize = 4 * 2 + CELLS * 4;

/// `Err` unless `count` records of at least `each` bytes fit in what is left of the file, so
/// that no count read from a file sizes an allocation beyond the file itself.
fn fits(r: &Reader<'_>, count: usize, each: usize, what: &str) -> Result<(), PrepIssue> {
    if count.saturating_mul(each) > r.0.len() {
        return Err(malformed(format!(
            "{count} {what} cannot fit in the {} bytes left",
            r.0.len()
        )));
    }
    Ok(())
}

/// `Err` naming `what` when the file's value differs from the scene's.
fn expect_eq<T: PartialEq + std::fmt::Debug>(
    what: &str,
    file: T,
    want: T,
) -> Result<(), PrepIssue> {
    if file == want {
        Ok(())
    } else {
        Err(malformed(format!(
            "{what}: the file holds {file:?}, the scene needs {want:?}"
        )))
    }
}

/// Reads what precedes the states (name, settings, objects, grid) into an empty builder,
/// rebuilding the state graph; returns it with the number of states, checked against the
/// graph. Every count is bounded by the bytes that follow it and, with `expect`, must equal
/// the scene's.
fn read_preamble(
    r: &mut Reader<'_>,
    expect: Option<&Expected<'_>>,
) -> Result<(Builder, usize), PrepIssue> {
    let scene = r.str()?;
    let config: PerceptionConfig =
        serde_json::from_str(&r.str()?).map_err(|e| malformed(format!("config: {e}")))?;
    config.validate().map_err(|e| malformed(e.to_string()))?;
    let nodes = r.u32()? as usize;
    if nodes > MAX_NODES {
        return Err(malformed(format!("{nodes} nodes: at most {MAX_NODES}")));
    }
    let n_obj = r.u32()? as usize;
    if let Some(e) = expect {
        expect_eq("scene", scene.as_str(), e.scene.name.as_str())?;
        expect_eq("settings", &config, e.config)?;
        expect_eq("nodes", nodes, e.nodes)?;
        expect_eq("objects", n_obj, e.scene.objects.len())?;
    }
    // Objects are indexed with 16 bits; each takes a type byte and a name's length at least.
    if n_obj > usize::from(u16::MAX) + 1 {
        return Err(malformed(format!("{n_obj} objects: at most 65536")));
    }
    fits(r, n_obj, 5, "objects")?;
    let mut object_types = Vec::with_capacity(n_obj);
    let mut object_ids = Vec::with_capacity(n_obj);
    for _ in 0..n_obj {
        let t = r.u8()?;
        object_types.push(
            ObjectType::from_index(usize::from(t))
                .ok_or_else(|| malformed(format!("unknown object type index {t}")))?,
        );
        object_ids.push(r.str()?);
    }
    if let Some(e) = expect {
        let want: Vec<_> = e.scene.objects.iter().map(|o| o.object_type).collect();
        expect_eq("object types", &object_types, &want)?;
        let want: Vec<_> = e.scene.objects.iter().map(|o| &o.id).collect();
        expect_eq("object ids", object_ids.iter().collect::<Vec<_>>(), want)?;
    }
    let step = r.f32()?;
    let n_pts = r.u32()? as usize;
    fits(r, n_pts, 8, "grid points")?;
    let mut pts = Vec::with_capacity(n_pts);
    for _ in 0..n_pts {
        pts.push(GridPoint {
            x: r.i32()?,
            z: r.i32()?,
        });
    }
    if let Some(e) = expect {
        expect_eq("grid step", step, e.scene.grid.step())?;
        expect_eq("grid points", pts.as_slice(), e.scene.grid.points())?;
    }
    let grid = Grid::new(step, pts).map_err(|e| malformed(format!("grid: {e}")))?;
    let graph =
        StateGraph::build(&grid, &config.nav).map_err(|e| malformed(format!("graph: {e}")))?;
    let n_states = r.u32()? as usize;
    if n_states != graph.len() {
        return Err(malformed(format!(
            "{n_states} states, the graph has {}",
            graph.len()
        )));
    }
    fits(r, n_states, MIN_STATE_BYTES, "states")?;
    let b = Builder::with_parts(scene, nodes, config, graph, object_types, object_ids);
    Ok((b, n_states))
}

/// Recomputes the checksum of a file whose payload a test edited, so that only the checks
/// behind the checksum can reject it; returns the payload's offset.
#[cfg(test)]
pub(super) fn reseal(bytes: &mut [u8]) -> usize {
    let crc = checksum(&bytes[MAGIC.len()..HEADER_LEN - 4], &bytes[HEADER_LEN..]);
    bytes[HEADER_LEN - 4..HEADER_LEN].copy_from_slice(&crc.to_le_bytes());
    HEADER_LEN
}

fn malformed(what: String) -> PrepIssue {
    PrepIssue::Malformed(what)
}

/// The file's checksum: crc32 of the header fields after the magic (without the checksum
/// itself), then of the payload.
fn checksum(header: &[u8], payload: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(header);
    h.update(payload);
    h.finalize()
}

#[derive(Default)]
struct Writer(Vec<u8>);

impl Writer {
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn u16(&mut self, v: u16) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn i32(&mut self, v: i32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f32(&mut self, v: f32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn str(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.0.extend_from_slice(s.as_bytes());
    }

    /// One state's record: the sparse semantic map, the cell depths, the sparse context, the
    /// detections and the visible objects.
    fn state(&mut self, o: &Observation<'_>, nodes: usize) {
        let nz = o.semantic.iter().filter(|v| **v != 0).count();
        self.u16(nz as u16);
        for (i, v) in o.semantic.iter().enumerate() {
            if *v != 0 {
                self.u16(i as u16);
                self.u8(*v);
            }
        }
        for d in o.cell_depth {
            self.f32(*d);
        }
        let ctx: Vec<usize> = (0..nodes)
            .filter(|n| o.context[n * CONTEXT_COLS] != 0.0)
            .collect();
        self.u16(ctx.len() as u16);
        for n in ctx {
            self.u16(n as u16);
            for v in &o.context[n * CONTEXT_COLS..][..CONTEXT_COLS] {
                self.f32(*v);
            }
        }
        self.u16(o.detections.len() as u16);
        for d in o.detections {
            self.u16(d.object);
            self.u8(u8::from(d.visible) | (u8::from(d.spurious) << 1));
            for v in d.bbox {
                self.u16(v);
            }
            self.u32(d.pixels);
            self.f32(d.box_depth);
            self.f32(d.object_depth);
            self.f32(d.distance);
            self.f32(d.horizontal_distance);
        }
        self.u16(o.visible.len() as u16);
        for v in o.visible {
            self.u16(*v);
        }
    }
}

struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], PrepIssue> {
        if self.0.len() < N {
            return Err(PrepIssue::Truncated { what: "payload" });
        }
        let (a, b) = self.0.split_at(N);
        self.0 = b;
        Ok(a.try_into().expect("N bytes"))
    }
    fn u8(&mut self) -> Result<u8, PrepIssue> {
        Ok(self.take::<1>()?[0])
    }
    fn u16(&mut self) -> Result<u16, PrepIssue> {
        self.take().map(u16::from_le_bytes)
    }
    fn u32(&mut self) -> Result<u32, PrepIssue> {
        self.take().map(u32::from_le_bytes)
    }
    fn u64(&mut self) -> Result<u64, PrepIssue> {
        self.take().map(u64::from_le_bytes)
    }
    fn i32(&mut self) -> Result<i32, PrepIssue> {
        self.take().map(i32::from_le_bytes)
    }
    fn f32(&mut self) -> Result<f32, PrepIssue> {
        self.take().map(f32::from_le_bytes)
    }
    fn str(&mut self) -> Result<String, PrepIssue> {
        let n = self.u32()? as usize;
        if self.0.len() < n {
            return Err(PrepIssue::Truncated { what: "string" });
        }
        let (a, b) = self.0.split_at(n);
        self.0 = b;
        String::from_utf8(a.to_vec()).map_err(|_| malformed("invalid UTF-8".to_owned()))
    }

    /// One state's record into `o` (dense again), checking its indices against the scene in
    /// `b`.
    fn state(&mut self, b: &Builder, o: &mut ObservationBuf) -> Result<(), PrepIssue> {
        let nodes = b.nodes();
        let object_types = b.object_types();
        o.semantic.clear();
        o.semantic.resize((nodes + 1) * CELLS, 0);
        for _ in 0..self.u16()? {
            let i = usize::from(self.u16()?);
            let v = self.u8()?;
            *o.semantic
                .get_mut(i)
                .ok_or_else(|| malformed(format!("semantic index {i} out of range")))? = v;
        }
        o.cell_depth.clear();
        for _ in 0..CELLS {
            o.cell_depth.push(self.f32()?);
        }
        o.context.clear();
        o.context.resize(nodes * CONTEXT_COLS, 0.0);
        for _ in 0..self.u16()? {
            let node = usize::from(self.u16()?);
            if node >= nodes {
                return Err(malformed(format!("context node {node} out of range")));
            }
            for c in 0..CONTEXT_COLS {
                o.context[node * CONTEXT_COLS + c] = self.f32()?;
            }
        }
        o.detections.clear();
        for _ in 0..self.u16()? {
            let object = self.u16()?;
            let flags = self.u8()?;
            let bbox = [self.u16()?, self.u16()?, self.u16()?, self.u16()?];
            let object_type = *object_types
                .get(usize::from(object))
                .ok_or_else(|| malformed(format!("detection of unknown object {object}")))?;
            o.detections.push(Detection {
                object,
                object_type,
                visible: flags & 1 != 0,
                spurious: flags & 2 != 0,
                bbox,
                pixels: self.u32()?,
                box_depth: self.f32()?,
                object_depth: self.f32()?,
                distance: self.f32()?,
                horizontal_distance: self.f32()?,
            });
        }
        o.visible.clear();
        for _ in 0..self.u16()? {
            let v = self.u16()?;
            if usize::from(v) >= object_types.len() {
                return Err(malformed(format!("visible object {v} out of range")));
            }
            o.visible.push(v);
        }
        Ok(())
    }
}
