//! The inertia of a sparse symmetric matrix (the certificate's KKT matrix,
//! solver.md §9) from a sparse `L B L^T` factorisation with Bunch-Kaufman
//! pivoting by faer, checked by its backward error before its pivots are
//! believed.

use crate::nlp::{max_abs, Entry};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, supernodal::SymbolicSupernodalCholesky, CholeskySymbolicParams,
    SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::{SupernodalThreshold, SymbolicSupernodalParams};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, Mat, Par, Side};
use serde::Serialize;

/// Inertia of a symmetric matrix: numbers of positive, negative and zero eigenvalues.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Inertia {
    /// Positive eigenvalues.
    pub positive: usize,
    /// Negative eigenvalues.
    pub negative: usize,
    /// Zero eigenvalues.
    pub zero: usize,
}

impl Inertia {
    /// Counts one eigenvalue: zero when `|lambda| <= zero_pivot`.
    fn count(&mut self, lambda: f64, zero_pivot: f64) {
        if lambda.abs() <= zero_pivot {
            self.zero += 1;
        } else if lambda > 0.0 {
            self.positive += 1;
        } else {
            self.negative += 1;
        }
    }
}

/// Eigenvalues of the pivot blocks of the equilibrated KKT matrix at or
/// below this count as zero.
pub const ZERO_PIVOT: f64 = 1e-14;

/// Passes of the symmetric equilibration before the factorisation.
const RUIZ_PASSES: usize = 10;

/// Supernode amalgamation: adjacent supernodes merge while the merged one
/// has at most `.0` columns and a fraction of explicit zeros below `.1`.
/// Bunch-Kaufman pivots only within a supernode, so larger supernodes than
/// faer's default (which merges only up to 4 columns when zeros come in)
/// give it more room: on turn90's KKT matrix at `delta` 1e-4 to 1e-8 the
/// backward error is 3e-15 against 5e-12 with the default, for 40 % more
/// factor storage (solver.md §9).
const RELAX: &[(usize, f64)] = &[(16, 1.0), (64, 0.8), (256, 0.3), (usize::MAX, 0.05)];

/// Largest normwise backward error of a solve with the factors accepted as
/// evidence that the factorisation (and so its inertia) is sound.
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
    /// The factors solve the matrix too inaccurately (normwise backward
    /// error), or not at all (an exactly zero pivot: a singular matrix).
    Unstable(f64),
    /// faer chose a simplicial factorisation (which does not pivot) for a
    /// matrix that is not diagonal.
    Simplicial,
    /// A pivot block that is not finite.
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
            Self::Unstable(b) if b.is_finite() => {
                write!(
                    f,
                    "the L B L^T factors are inaccurate here (backward error {b:.1e})"
                )
            }
            Self::Unstable(_) => write!(
                f,
                "the L B L^T factors do not solve the matrix (a zero pivot: singular)"
            ),
            Self::Simplicial => write!(f, "faer chose a simplicial factorisation"),
            Self::NonFinitePivot => write!(f, "non-finite pivot"),
        }
    }
}

impl std::error::Error for InertiaError {}

/// The numeric factors: the supernodes' values (`B` on their diagonals),
/// and `B`'s subdiagonal (non-zero where a 2x2 pivot starts).
struct Factors {
    values: Vec<f64>,
    subdiag: Vec<f64>,
}

/// Inertia of the symmetric `dim x dim` matrix whose upper triangle is
/// `upper` (entries `(row, column, value)` with `row <= column`, no
/// duplicates), from the 1x1 and 2x2 pivot blocks of `B` in a sparse
/// `P M P^T = L B L^T` factorisation (faer, supernodal, in `ordering`,
/// Bunch-Kaufman pivoting within each supernode; Sylvester's law of
/// inertia) of the symmetrically equilibrated matrix (entries at most 1 in
/// magnitude). Block eigenvalues with `|lambda| <= zero_pivot` count as zero.
///
/// The pivoting is confined to supernodes, so the factorisation may still
/// lose accuracy; the factors are checked by solving `M x = M 1`: a
/// normwise backward error above [`BACKWARD_ERROR_LIMIT`] is an error,
/// never an inertia.
pub fn inertia(
    dim: usize,
    upper: &[Entry],
    zero_pivot: f64,
    ordering: Ordering,
) -> Result<Inertia, InertiaError> {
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
    let (forward, inverse) = match ordering {
        Ordering::Amd => (Vec::new(), Vec::new()),
        Ordering::Stagewise { variables } => stagewise(dim, variables, &upper),
    };
    let ordering = match ordering {
        Ordering::Amd => SymmetricOrdering::Amd,
        Ordering::Stagewise { .. } => {
            SymmetricOrdering::Custom(faer::perm::PermRef::new_checked(&forward, &inverse, dim))
        }
    };
    let symbolic = factorize_symbolic_cholesky(
        a.symbolic(),
        Side::Upper,
        ordering,
        CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
            supernodal_params: SymbolicSupernodalParams { relax: Some(RELAX) },
            ..Default::default()
        },
    )
    .map_err(|e| InertiaError::Faer(format!("{e:?}")))?;
    let SymbolicCholeskyRaw::Supernodal(supernodal) = symbolic.raw() else {
        // faer picks the simplicial factorisation, even when told not to,
        // only for a factor without off-diagonal entries: a diagonal matrix
        return diagonal_inertia(dim, &upper, zero_pivot);
    };
    let factors = factorise_and_check(dim, &upper, &a, &symbolic)?;
    count_pivots(supernodal, &factors, zero_pivot)
}

/// The inertia of a diagonal matrix (its diagonal entries are its
/// eigenvalues); [`InertiaError::Simplicial`] if it is not diagonal.
fn diagonal_inertia(dim: usize, upper: &[Entry], zero_pivot: f64) -> Result<Inertia, InertiaError> {
    if upper.iter().any(|&(r, c, v)| r != c && v != 0.0) {
        return Err(InertiaError::Simplicial);
    }
    let mut diagonal = vec![0.0; dim];
    for &(r, _, v) in upper.iter().filter(|e| e.0 == e.1) {
        if let Some(d) = diagonal.get_mut(r) {
            *d = v;
        }
    }
    let mut inertia = Inertia::default();
    for d in diagonal {
        inertia.count(d, zero_pivot);
    }
    Ok(inertia)
}

/// The elimination order of the factorisation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ordering {
    /// Approximate minimum degree (faer's): the least fill, for any matrix.
    Amd,
    /// For a KKT matrix whose first `variables` indices are the primal
    /// variables in the order of the knots: the variables in that order, and
    /// each constraint row's multiplier right after the last variable it
    /// touches. The matrix is banded, a supernode holds the variables and
    /// multipliers of neighbouring knots, and Bunch-Kaufman pivots among
    /// them (the stages of a Riccati recursion). AMD's order separates a
    /// multiplier from its variables, which confines the pivoting and loses
    /// accuracy on the certificate's KKT matrices.
    Stagewise {
        /// Number of primal variables (the leading indices).
        variables: usize,
    },
}

/// The stagewise permutation (`forward[new] = old`, `inverse[old] = new`).
fn stagewise(dim: usize, variables: usize, upper: &[Entry]) -> (Vec<usize>, Vec<usize>) {
    // sort key: (last variable touched, 1 for a multiplier) or (index, 0)
    let mut key: Vec<(usize, u8)> = (0..dim)
        .map(|i| if i < variables { (i, 0) } else { (0, 1) })
        .collect();
    for &(r, c, _) in upper {
        if r < variables && c >= variables {
            if let Some(k) = key.get_mut(c) {
                k.0 = k.0.max(r);
            }
        }
    }
    let mut forward: Vec<usize> = (0..dim).collect();
    forward.sort_by_key(|&i| (key.get(i).copied().unwrap_or((usize::MAX, 1)), i));
    let mut inverse = vec![0usize; dim];
    for (new, &old) in forward.iter().enumerate() {
        if let Some(slot) = inverse.get_mut(old) {
            *slot = new;
        }
    }
    (forward, inverse)
}

/// Symmetric equilibration `S M S` (Ruiz): the same inertia (Sylvester), a
/// better-scaled matrix for the pivoting to choose in.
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

/// The numeric `L B L^T` factors, checked by the normwise backward error
/// `|M x - b| / (|M| |x| + |b|)` of a solve of `M x = M 1`.
fn factorise_and_check(
    dim: usize,
    upper: &[Entry],
    a: &SparseColMat<usize, f64>,
    symbolic: &SymbolicCholesky<usize>,
) -> Result<Factors, InertiaError> {
    let mut values = vec![0.0f64; symbolic.len_val()];
    let mut subdiag = vec![0.0f64; dim];
    let mut forward = vec![0usize; dim];
    let mut inverse = vec![0usize; dim];
    let par = Par::Seq;
    let mut buf = MemBuffer::new(
        symbolic
            .factorize_numeric_intranode_lblt_scratch::<f64>(par, Default::default())
            .or(symbolic.solve_in_place_scratch::<f64>(1, par)),
    );
    let lblt = symbolic.factorize_numeric_intranode_lblt(
        &mut values,
        &mut subdiag,
        &mut forward,
        &mut inverse,
        a.as_ref(),
        Side::Upper,
        par,
        MemStack::new(&mut buf),
        Default::default(),
    );
    let ones = vec![1.0; dim];
    let b = symmetric_product(dim, upper, &ones);
    let mut x = Mat::<f64>::from_fn(dim, 1, |i, _| b.get(i).copied().unwrap_or(0.0));
    lblt.solve_in_place_with_conj(Conj::No, x.as_mut(), par, MemStack::new(&mut buf));
    let xv: Vec<f64> = (0..dim).map(|i| x[(i, 0)]).collect();
    let mx = symmetric_product(dim, upper, &xv);
    let abs: Vec<Entry> = upper.iter().map(|&(r, c, v)| (r, c, v.abs())).collect();
    let row_sums = symmetric_product(dim, &abs, &ones);
    let r: Vec<f64> = mx.iter().zip(&b).map(|(p, q)| p - q).collect();
    let backward =
        max_abs(&r) / (max_abs(&row_sums) * max_abs(&xv) + max_abs(&b)).max(f64::MIN_POSITIVE);
    // false for NaN
    if backward <= BACKWARD_ERROR_LIMIT {
        Ok(Factors { values, subdiag })
    } else {
        Err(InertiaError::Unstable(backward))
    }
}

/// The eigenvalues' signs of `B`'s pivot blocks, read from each supernode's
/// diagonal block (column-major, `B` on its diagonal) and `subdiag`.
fn count_pivots(
    symbolic: &SymbolicSupernodalCholesky<usize>,
    factors: &Factors,
    zero_pivot: f64,
) -> Result<Inertia, InertiaError> {
    let mut inertia = Inertia::default();
    let mut count = |lambda: f64| inertia.count(lambda, zero_pivot);
    let ends = symbolic
        .supernode_begin()
        .iter()
        .zip(symbolic.supernode_end());
    for (s, (&begin, &end)) in ends.enumerate() {
        let ncols = end.saturating_sub(begin);
        let nrows = ncols + symbolic.supernode(s).pattern().len();
        let offset = symbolic.col_ptr_for_val().get(s).copied().unwrap_or(0);
        let diagonal = |i: usize| {
            factors
                .values
                .get(offset + i * nrows + i)
                .copied()
                .unwrap_or(f64::NAN)
        };
        let mut i = 0;
        while i < ncols {
            let sub = factors.subdiag.get(begin + i).copied().unwrap_or(f64::NAN);
            if sub == 0.0 {
                let d = diagonal(i);
                if !d.is_finite() {
                    return Err(InertiaError::NonFinitePivot);
                }
                count(d);
                i += 1;
            } else {
                // the 2x2 block [[a, b], [b, c]]: eigenvalues m +- r
                let (a, c) = (diagonal(i), diagonal(i + 1));
                let (m, r) = ((a + c) / 2.0, ((a - c) / 2.0).hypot(sub));
                if !(m.is_finite() && r.is_finite()) {
                    return Err(InertiaError::NonFinitePivot);
                }
                count(m + r);
                count(m - r);
                i += 2;
            }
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
