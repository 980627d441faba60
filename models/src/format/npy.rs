//! NPY files (format version 1.0, little-endian f64, C order), written atomically, so eigenvalues,
//! modes and stresses load with `numpy.load`.

use std::path::{Path, PathBuf};

use rigidity_core::analysis::Analysis;
use rigidity_core::faer::Mat;

use crate::error::ModelError;

/// The arrays of a dense analysis of any system as NPY files `PREFIX_hessian.npy`, `_gram.npy`,
/// `_prestress.npy` (the eigenvalues), `_zero_modes.npy` (N_dof x m, the nontrivial zero modes)
/// and `_self_stresses.npy` (M x N_s), each written atomically; the paths written, in that
/// order. An error for a sparse analysis, which keeps no complete spectra or bases.
pub fn write_analysis(prefix: &str, a: &Analysis) -> Result<Vec<PathBuf>, ModelError> {
    let (Some(bases), Some(gram)) = (&a.bases, &a.gram) else {
        return Err(ModelError::Invalid(
            "NPY arrays need the dense analysis (--method dense)".into(),
        ));
    };
    let rows = |m: &Mat<f64>| -> Vec<f64> {
        (0..m.nrows()).flat_map(|i| (0..m.ncols()).map(move |j| m[(i, j)])).collect()
    };
    let (z, s) = (&bases.nontrivial, &bases.self_stresses);
    let arrays: [(&str, Vec<usize>, Vec<f64>); 5] = [
        ("hessian", vec![a.hessian.values.len()], a.hessian.values.clone()),
        ("gram", vec![gram.values.len()], gram.values.clone()),
        ("prestress", vec![a.prestress.values.len()], a.prestress.values.clone()),
        ("zero_modes", vec![z.nrows(), z.ncols()], rows(z)),
        ("self_stresses", vec![s.nrows(), s.ncols()], rows(s)),
    ];
    let mut written = Vec::new();
    for (name, shape, data) in arrays {
        let path = PathBuf::from(format!("{prefix}_{name}.npy"));
        write_npy(&path, &shape, &data)?;
        written.push(path);
    }
    Ok(written)
}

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
