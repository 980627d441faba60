//! Densities of states exactly as the paper's Appendix C.
//!
//! Zero modes removed; the remaining eigenvalues sorted and cut into bins holding equal numbers of
//! eigenvalues (equiprobable binning, 150 bins by default); each bin's density is its share of the
//! eigenvalues divided by its width, so the histogram integrates to one; then a centred moving
//! average of window 3. Several samples are pooled by concatenating their eigenvalues.

/// A density of states on positive values (pass |lambda| for a negative branch).
#[derive(Debug, Clone, PartialEq)]
pub struct Dos {
    /// Bin edges, ascending (bins + 1 of them).
    pub edges: Vec<f64>,
    /// Geometric bin centres (the plots use a logarithmic eigenvalue axis).
    pub centers: Vec<f64>,
    /// Density per bin before smoothing.
    pub raw: Vec<f64>,
    /// Density per bin after the moving average.
    pub density: Vec<f64>,
    /// Number of eigenvalues binned.
    pub count: usize,
}

/// Equiprobable-binned, normalised, smoothed density of the positive `values` (non-positive
/// values are ignored: remove zero modes first, pass negatives as |lambda| separately).
/// `weight` scales the normalisation: pass the fraction of the whole spectrum these values are,
/// so that a negative and a positive branch share one normalisation.
pub fn density_of_states(values: &[f64], bins: usize, window: usize, weight: f64) -> Dos {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| *x > 0.0 && x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let bins = bins.min(n / 2).max(if n >= 2 { 1 } else { 0 });
    if bins == 0 {
        return Dos {
            edges: Vec::new(),
            centers: Vec::new(),
            raw: Vec::new(),
            density: Vec::new(),
            count: n,
        };
    }
    // Bin k holds v[b_k..b_{k+1}) with b_k = round(k n / bins); edges sit halfway between bins.
    let bounds: Vec<usize> = (0..=bins).map(|k| (k * n + bins / 2) / bins).collect();
    let mut edges = Vec::with_capacity(bins + 1);
    edges.push(v[0]);
    for k in 1..bins {
        let b = bounds[k];
        edges.push(0.5 * (v[b - 1] + v[b]));
    }
    edges.push(v[n - 1]);
    let mut raw = Vec::with_capacity(bins);
    let mut centers = Vec::with_capacity(bins);
    for k in 0..bins {
        let count = (bounds[k + 1] - bounds[k]) as f64;
        let width = edges[k + 1] - edges[k];
        raw.push(if width > 0.0 { weight * count / n as f64 / width } else { 0.0 });
        centers.push((edges[k] * edges[k + 1]).sqrt());
    }
    let density = moving_average(&raw, window);
    Dos { edges, centers, raw, density, count: n }
}

/// Centred moving average; near the ends the window shrinks symmetrically.
pub fn moving_average(x: &[f64], window: usize) -> Vec<f64> {
    let half = window / 2;
    (0..x.len())
        .map(|i| {
            let h = half.min(i).min(x.len() - 1 - i);
            let s = &x[i - h..=i + h];
            s.iter().sum::<f64>() / s.len() as f64
        })
        .collect()
}
