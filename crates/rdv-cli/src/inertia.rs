//! The inertia of a sparse symmetric matrix (the certificate's KKT matrix,
//! solver.md §9) from a sparse `LDL^T` factorisation by faer, checked by its
//! backward error before its pivots are believed.

use crate::nlp::{max_abs, Entry};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw,
    SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, Mat, Par, Side};
use serde::Serialize;

/// Inertia of a symmetric matrix: numbers of positive, negative and zero eigenvalues.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Inertia {
    /// Positive eigenvalues.
    pub positive: usize,
    /// Negative eigenvalues.
    pub negative: usize,
    /// Zero eigenvalues.
    pub zero: usize,
}

/// Pivots of the equilibrated KKT matrix at or below this count as zero.
pub const ZERO_PIVOT: f64 = 1e-14;

/// Passes of the symmetric equilibration before the factorisation.
const RUIZ_PASSES: usize = 10;

/// Largest normwise backward error of a solve with the `LDL^T` factors
/// accepted as evidence that the factorisation (and so its inertia) is sound.
pub const BACKWARD_ERROR_LIMIT: f64 = 1e-10;

/// Why no inertia could be read.
#[derive(Clone, Debug, PartialEq)]
pub enum InertiaError {
    /// No factorisation was attempted.
    NotTried,
    /// An entry below the diagonal, out of range, or not finite.
    BadEntries,
    /// faer refused the matrix or its structure.
    Faer(String),
    /// The factorisation without pivoting met a zero pivot.
    BrokeDown(String),
    /// The factors solve the matrix too inaccurately (normwise backward error).
    Unstable(f64),
    /// faer chose a supernodal factorisation, whose `D` is not read here.
    Supernodal,
    /// A column of the factor that does not start at its diagonal.
    Layout(usize),
    /// A pivot that is not finite.
    NonFinitePivot,
}

impl std::fmt::Display for InertiaError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NotTried => write!(f, "no regularisation tried"),
            Self::BadEntries => {
                write!(f, "matrix entries out of the upper triangle or not finite")
            }
            Self::Faer(e) => write!(f, "{e}"),
            Self::BrokeDown(e) => write!(f, "LDL^T without pivoting broke down: {e}"),
            Self::Unstable(b) => {
                write!(
                    f,
                    "LDL^T without pivoting is unstable here (backward error {b:.1e})"
                )
            }
            Self::Supernodal => write!(f, "faer chose a supernodal factorisation"),
            Self::Layout(j) => write!(f, "column {j} of the factor does not start at its diagonal"),
            Self::NonFinitePivot => write!(f, "non-finite pivot"),
        }
    }
}

impl std::error::Error for InertiaError {}

/// Inertia of the symmetric `dim x dim` matrix whose upper triangle is
/// `upper` (entries `(row, column, value)` with `row <= column`, no
/// duplicates), from the signs of `D` in a sparse `LDL^T` factorisation
/// (faer, simplicial, AMD ordering, no pivoting; Sylvester's law of
/// inertia) of the symmetrically equilibrated matrix (entries at most 1 in
/// magnitude). Pivots with `|d| <= zero_pivot` count as zero.
///
/// Without pivoting the factorisation may break down or lose accuracy on an
/// indefinite matrix, so the factors are checked by solving `M x = M 1`:
/// a normwise backward error above [`BACKWARD_ERROR_LIMIT`] is an error,
/// never an inertia.
pub fn inertia(dim: usize, upper: &[Entry], zero_pivot: f64) -> Result<Inertia, InertiaError> {
    if upper
        .iter()
        .any(|&(r, c, v)| r > c || c >= dim || !v.is_finite())
    {
        return Err(InertiaError::BadEntries);
    }
    let upper = equilibrate(dim, upper);
    let triplets: Vec<Triplet<usize, usize, f64>> = upper
        .iter()
        .map(|&(r, c, v)| Triplet::new(r, c, v))
        .collect();
    let a = SparseColMat::<usize, f64>::try_new_from_triplets(dim, dim, &triplets)
        .map_err(|e| InertiaError::Faer(format!("{e:?}")))?;
    let symbolic = factorize_symbolic_cholesky(
        a.symbolic(),
        Side::Upper,
        SymmetricOrdering::Amd,
        CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
            ..Default::default()
        },
    )
    .map_err(|e| InertiaError::Faer(format!("{e:?}")))?;
    let values = factorise_and_check(dim, &upper, &a, &symbolic)?;
    count_pivots(dim, &symbolic, &values, zero_pivot)
}

/// Symmetric equilibration `S M S` (Ruiz): the same inertia (Sylvester), a
/// factorisation without pivoting far better behaved.
fn equilibrate(dim: usize, upper: &[Entry]) -> Vec<Entry> {
    let mut scale = vec![1.0f64; dim];
    for _ in 0..RUIZ_PASSES {
        let mut row_max = vec![0.0f64; dim];
        for &(r, c, v) in upper {
            let a = (v * scale[r] * scale[c]).abs();
            row_max[r] = row_max[r].max(a);
            row_max[c] = row_max[c].max(a);
        }
        for (s, m) in scale.iter_mut().zip(&row_max) {
            if *m > 0.0 {
                *s /= m.sqrt();
            }
        }
    }
    upper
        .iter()
        .map(|&(r, c, v)| (r, c, v * scale[r] * scale[c]))
        .collect()
}

/// The numeric `LDL^T` factor's values, checked by the normwise backward
/// error `|M x - b| / (|M| |x| + |b|)` of a solve of `M x = M 1`.
fn factorise_and_check(
    dim: usize,
    upper: &[Entry],
    a: &SparseColMat<usize, f64>,
    symbolic: &SymbolicCholesky<usize>,
) -> Result<Vec<f64>, InertiaError> {
    let mut values = vec![0.0f64; symbolic.len_val()];
    let par = Par::Seq;
    let mut buf = MemBuffer::new(
        symbolic
            .factorize_numeric_ldlt_scratch::<f64>(par, Default::default())
            .or(symbolic.solve_in_place_scratch::<f64>(1, par)),
    );
    let ldlt = symbolic
        .factorize_numeric_ldlt(
            &mut values,
            a.as_ref(),
            Side::Upper,
            Default::default(),
            par,
            MemStack::new(&mut buf),
            Default::default(),
        )
        .map_err(|e| InertiaError::BrokeDown(format!("{e:?}")))?;
    let ones = vec![1.0; dim];
    let b = symmetric_product(dim, upper, &ones);
    let mut x = Mat::<f64>::from_fn(dim, 1, |i, _| b.get(i).copied().unwrap_or(0.0));
    ldlt.solve_in_place_with_conj(Conj::No, x.as_mut(), par, MemStack::new(&mut buf));
    let xv: Vec<f64> = (0..dim).map(|i| x[(i, 0)]).collect();
    let mx = symmetric_product(dim, upper, &xv);
    let abs: Vec<Entry> = upper.iter().map(|&(r, c, v)| (r, c, v.abs())).collect();
    let row_sums = symmetric_product(dim, &abs, &ones);
    let r: Vec<f64> = mx.iter().zip(&b).map(|(p, q)| p - q).collect();
    let backward =
        max_abs(&r) / (max_abs(&row_sums) * max_abs(&xv) + max_abs(&b)).max(f64::MIN_POSITIVE);
    // false for NaN
    if backward <= BACKWARD_ERROR_LIMIT {
        Ok(values)
    } else {
        Err(InertiaError::Unstable(backward))
    }
}

/// The signs of `D` on the simplicial factor's diagonal.
fn count_pivots(
    dim: usize,
    symbolic: &SymbolicCholesky<usize>,
    values: &[f64],
    zero_pivot: f64,
) -> Result<Inertia, InertiaError> {
    let SymbolicCholeskyRaw::Simplicial(s) = symbolic.raw() else {
        return Err(InertiaError::Supernodal);
    };
    let (col_ptr, row_idx) = (s.col_ptr(), s.row_idx());
    let mut inertia = Inertia {
        positive: 0,
        negative: 0,
        zero: 0,
    };
    for j in 0..dim {
        // the simplicial factor stores D on the diagonal, first in each column
        let first = col_ptr.get(j).copied().unwrap_or(usize::MAX);
        if row_idx.get(first) != Some(&j) {
            return Err(InertiaError::Layout(j));
        }
        let d = values.get(first).copied().unwrap_or(f64::NAN);
        if !d.is_finite() {
            return Err(InertiaError::NonFinitePivot);
        }
        if d.abs() <= zero_pivot {
            inertia.zero += 1;
        } else if d > 0.0 {
            inertia.positive += 1;
        } else {
            inertia.negative += 1;
        }
    }
    Ok(inertia)
}

/// `M v` for the symmetric `M` given by its upper triangle.
fn symmetric_product(dim: usize, upper: &[Entry], v: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; dim];
    for &(r, c, a) in upper {
        let (Some(&vr), Some(&vc)) = (v.get(r), v.get(c)) else {
            continue;
        };
        if let Some(o) = out.get_mut(r) {
            *o += a * vc;
        }
        if r != c {
            if let Some(o) = out.get_mut(c) {
                *o += a * vr;
            }
        }
    }
    out
}
