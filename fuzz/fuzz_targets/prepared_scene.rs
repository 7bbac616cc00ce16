//! A prepared-scene file. The first byte picks the mode: even, the input is the whole file
//! (header, checksum and all); odd, the rest is a payload given a valid header and checksum,
//! so that the parser behind the checksum (counts, grid, states) is reached.
#![no_main]
use libfuzzer_sys::fuzz_target;
use perception::PreparedScene;

fn sealed(payload: &[u8]) -> Vec<u8> {
    let mut head = Vec::new();
    head.extend_from_slice(&perception::FORMAT_VERSION.to_le_bytes());
    head.extend_from_slice(&[0u8; 24]); // fingerprints: not checked by `from_bytes`
    head.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    let mut h = crc32fast::Hasher::new();
    h.update(&head);
    h.update(payload);
    let mut out = b"OBJNAVPS".to_vec();
    out.extend_from_slice(&head);
    out.extend_from_slice(&h.finalize().to_le_bytes());
    out.extend_from_slice(payload);
    out
}

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    if mode % 2 == 0 {
        let _ = PreparedScene::from_bytes(rest);
    } else {
        let _ = PreparedScene::from_bytes(&sealed(rest));
    }
});
