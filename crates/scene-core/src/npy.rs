//! A small reader for NumPy `.npy` files holding a 2-D float array.
//!
//! Only what the layouts need: format versions 1–3, little-endian `<f8` or `<f4`, C order.

use std::path::Path;

use crate::{Error, Result};

/// A 2-D array of f64 read from an `.npy` file, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Array2 {
    /// Number of rows.
    pub rows: usize,
    /// Number of columns.
    pub cols: usize,
    /// `rows * cols` values, row-major.
    pub data: Vec<f64>,
}

/// Parses the bytes of an `.npy` file holding a 2-D float array; `path` names it in errors.
///
/// # Errors
/// [`Error::Npy`] for a bad magic string, header or data length, [`Error::NpyDtype`] for a dtype
/// other than `<f8`/`<f4`, [`Error::NpyShape`] for an array that is not 2-D.
pub fn parse_2d(bytes: &[u8], path: &Path) -> Result<Array2> {
    let bad = |reason: &str| Error::Npy {
        path: path.to_owned(),
        reason: reason.to_owned(),
    };
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(bad("missing the \\x93NUMPY magic string"));
    }
    let major = bytes[6];
    let (header_len, start) = match major {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 => {
            if bytes.len() < 12 {
                return Err(bad("truncated header length"));
            }
            (
                u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
                12,
            )
        }
        v => return Err(bad(&format!("unsupported format version {v}"))),
    };
    let header = bytes
        .get(start..start + header_len)
        .ok_or_else(|| bad("truncated header"))?;
    let header = std::str::from_utf8(header).map_err(|_| bad("header is not text"))?;
    let dtype = dict_value(header, "descr").ok_or_else(|| bad("header has no 'descr'"))?;
    let dtype = dtype.trim_matches(|c| c == '\'' || c == '"').to_owned();
    let fortran = dict_value(header, "fortran_order").ok_or_else(|| bad("no 'fortran_order'"))?;
    if fortran.trim() != "False" {
        return Err(bad("Fortran-ordered arrays are not supported"));
    }
    let shape_text = dict_value(header, "shape").ok_or_else(|| bad("header has no 'shape'"))?;
    let shape: Vec<usize> = shape_text
        .trim_matches(|c| c == '(' || c == ')')
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<usize>()
                .map_err(|_| bad("shape is not a tuple of integers"))
        })
        .collect::<Result<_>>()?;
    let width = match dtype.as_str() {
        "<f8" => 8,
        "<f4" => 4,
        _ => {
            return Err(Error::NpyDtype {
                path: path.to_owned(),
                dtype,
            });
        }
    };
    if shape.len() != 2 {
        return Err(Error::NpyShape {
            path: path.to_owned(),
            shape,
        });
    }
    let (rows, cols) = (shape[0], shape[1]);
    let body = &bytes[start + header_len..];
    let Some(n_bytes) = rows.checked_mul(cols).and_then(|n| n.checked_mul(width)) else {
        return Err(bad(&format!("shape ({rows}, {cols}) is too large")));
    };
    if body.len() != n_bytes {
        return Err(bad(&format!(
            "expected {n_bytes} data bytes for shape ({rows}, {cols}), found {}",
            body.len()
        )));
    }
    let data = if width == 8 {
        body.chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("chunk of 8")))
            .collect()
    } else {
        body.chunks_exact(4)
            .map(|c| f64::from(f32::from_le_bytes(c.try_into().expect("chunk of 4"))))
            .collect()
    };
    Ok(Array2 { rows, cols, data })
}

/// Reads an `.npy` file holding a 2-D float array.
///
/// # Errors
/// [`Error::Io`] when the file cannot be read, else as [`parse_2d`].
pub fn read_2d(path: &Path) -> Result<Array2> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })?;
    parse_2d(&bytes, path)
}

/// Encodes a 2-D f64 array as `.npy` version 1.0 bytes (used by tests and tools).
///
/// # Panics
/// When `data.len() != rows * cols`.
pub fn encode_2d(rows: usize, cols: usize, data: &[f64]) -> Vec<u8> {
    assert_eq!(rows * cols, data.len(), "data length must match the shape");
    let mut header =
        format!("{{'descr': '<f8', 'fortran_order': False, 'shape': ({rows}, {cols}), }}");
    // Pad so that magic (6) + version (2) + length (2) + header is a multiple of 64, ending in \n.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + data.len() * 8);
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(
        &u16::try_from(header.len())
            .expect("short header")
            .to_le_bytes(),
    );
    out.extend_from_slice(header.as_bytes());
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// The raw text of `key`'s value in a Python dict literal header.
fn dict_value<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let pos = header
        .find(&format!("'{key}'"))
        .or_else(|| header.find(&format!("\"{key}\"")))?;
    let rest = &header[pos + key.len() + 2..];
    let rest = rest.trim_start().strip_prefix(':')?.trim_start();
    if rest.starts_with('(') {
        let end = rest.find(')')?;
        Some(&rest[..=end])
    } else {
        let end = rest.find(',').or_else(|| rest.find('}'))?;
        Some(rest[..end].trim())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("test.npy")
    }

    #[test]
    fn round_trip() {
        let data = [1.5, -2.0, 0.25, 3.0];
        let bytes = encode_2d(2, 2, &data);
        let a = parse_2d(&bytes, p()).unwrap();
        assert_eq!((a.rows, a.cols), (2, 2));
        assert_eq!(a.data, data);
    }

    /// An .npy file with an arbitrary header dict and body.
    fn raw(descr: &str, shape: &str, body: &[u8]) -> Vec<u8> {
        let header =
            format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}\n");
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend_from_slice(&u16::try_from(header.len()).unwrap().to_le_bytes());
        out.extend_from_slice(header.as_bytes());
        out.extend_from_slice(body);
        out
    }

    #[test]
    fn float32_is_accepted() {
        let mut body = 1.5f32.to_le_bytes().to_vec();
        body.extend_from_slice(&(-0.25f32).to_le_bytes());
        let a = parse_2d(&raw("<f4", "(1, 2)", &body), p()).unwrap();
        assert_eq!(a.data, vec![1.5, -0.25]);
    }

    #[test]
    fn wrong_dtype_is_a_typed_error() {
        let b = raw("<i8", "(1, 2)", &[0; 16]);
        assert!(matches!(parse_2d(&b, p()), Err(Error::NpyDtype { dtype, .. }) if dtype == "<i8"));
        let b = raw(">f8", "(1, 2)", &[0; 16]);
        assert!(matches!(parse_2d(&b, p()), Err(Error::NpyDtype { .. })));
    }

    #[test]
    fn wrong_shape_and_truncation_are_errors() {
        let b = raw("<f8", "(4,)", &[0; 32]);
        assert!(
            matches!(parse_2d(&b, p()), Err(Error::NpyShape { shape, .. }) if shape == vec![4])
        );
        let bytes = encode_2d(2, 2, &[0.0; 4]);
        assert!(matches!(
            parse_2d(&bytes[..100], p()),
            Err(Error::Npy { .. })
        ));
        assert!(matches!(
            parse_2d(&bytes[..bytes.len() - 3], p()),
            Err(Error::Npy { .. })
        ));
        assert!(matches!(
            parse_2d(b"not numpy", p()),
            Err(Error::Npy { .. })
        ));
        // A shape whose byte count overflows is an error, not an overflow.
        let b = raw("<f8", "(4294967296, 4294967296)", &[0; 16]);
        assert!(
            matches!(parse_2d(&b, p()), Err(Error::Npy { ref reason, .. }) if reason.contains("too large"))
        );
    }

    proptest::proptest! {
        #[test]
        fn encoding_then_parsing_round_trips(
            rows in 0usize..20,
            cols in 0usize..5,
            seed in proptest::collection::vec(-1e6f64..1e6, 100),
        ) {
            let data: Vec<f64> = (0..rows * cols).map(|i| seed[i % seed.len()]).collect();
            let a = parse_2d(&encode_2d(rows, cols, &data), p()).unwrap();
            proptest::prop_assert_eq!((a.rows, a.cols), (rows, cols));
            proptest::prop_assert_eq!(a.data, data);
        }
    }
}
