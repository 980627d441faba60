//! NPY files (format version 1.0, little-endian f64, C order), written atomically, so eigenvalues,
//! modes and stresses load with `numpy.load`.

use std::path::Path;

use crate::error::ModelError;

/// The bytes of an NPY file holding `data` with `shape` (row-major).
pub fn npy_bytes(shape: &[usize], data: &[f64]) -> Result<Vec<u8>, ModelError> {
    let n: usize = shape.iter().product();
    if n != data.len() {
        return Err(ModelError::Invalid(format!(
            "NPY shape {shape:?} holds {n} values, {} given",
            data.len()
        )));
    }
    let dims = match shape.len() {
        1 => format!("({},)", shape[0]),
        _ => format!("({})", shape.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")),
    };
    let mut header = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {dims}, }}");
    // Magic (6) + version (2) + header length (2) + header, padded with spaces to a multiple of
    // 64 bytes and ended by a newline.
    let total = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - total % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + 8 * data.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for x in data {
        out.extend_from_slice(&x.to_le_bytes());
    }
    Ok(out)
}

/// Write an NPY file atomically.
pub fn write_npy(path: &Path, shape: &[usize], data: &[f64]) -> Result<(), ModelError> {
    crate::format::io::write_atomic(path, &npy_bytes(shape, data)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_is_aligned_and_data_follows() {
        let b = npy_bytes(&[2, 3], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap();
        assert_eq!(&b[..8], b"\x93NUMPY\x01\x00");
        let hlen = u16::from_le_bytes([b[8], b[9]]) as usize;
        assert_eq!((10 + hlen) % 64, 0);
        let header = std::str::from_utf8(&b[10..10 + hlen]).unwrap();
        assert!(header.starts_with("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }"));
        assert!(header.ends_with('\n'));
        let data: Vec<f64> =
            b[10 + hlen..].chunks(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect();
        assert_eq!(data, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let one = npy_bytes(&[3], &[1.0, 2.0, 3.0]).unwrap();
        assert!(std::str::from_utf8(&one[10..70]).unwrap().contains("'shape': (3,)"));
        assert!(npy_bytes(&[2, 2], &[1.0]).is_err());
    }
}
