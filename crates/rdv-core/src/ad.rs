//! Forward-mode automatic differentiation over a generic scalar.
//!
//! Every model formula in this crate is written once, generic over [`Scalar`],
//! and evaluated with `f64` (values), [`Dual`] (value and gradient) or
//! [`Dual2`] (value, gradient and Hessian). The derivatives are exact to
//! round-off (solver.md requires exact first and second derivatives); no finite
//! differences are used in the product.

use core::ops::{Add, Div, Mul, Neg, Sub};

/// A real number type the model formulas can be evaluated with.
pub trait Scalar:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// A constant (all derivatives zero).
    fn cst(v: f64) -> Self;
    /// The value (the real part).
    fn re(&self) -> f64;
    /// Applies a scalar function given its value `f`, first derivative `df`
    /// and second derivative `d2f` at `self.re()` (the chain rule).
    fn chain(self, f: f64, df: f64, d2f: f64) -> Self;

    /// Sine.
    fn sin(self) -> Self {
        let (s, c) = libm::sincos(self.re());
        self.chain(s, c, -s)
    }
    /// Cosine.
    fn cos(self) -> Self {
        let (s, c) = libm::sincos(self.re());
        self.chain(c, -s, -c)
    }
    /// Sine and cosine together (one argument reduction for both).
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = libm::sincos(self.re());
        (self.chain(s, c, -s), self.chain(c, -s, -c))
    }
    /// Square root (NaN below zero, as `f64::sqrt`).
    fn sqrt(self) -> Self {
        let r = libm::sqrt(self.re());
        self.chain(r, 0.5 / r, -0.25 / (r * r * r))
    }
    /// Arc sine (NaN outside [-1, 1]).
    fn asin(self) -> Self {
        let v = self.re();
        let q = 1.0 - v * v;
        let d = 1.0 / libm::sqrt(q);
        self.chain(libm::asin(v), d, v * d / q)
    }
    /// Hyperbolic tangent.
    fn tanh(self) -> Self {
        let t = libm::tanh(self.re());
        let d = 1.0 - t * t;
        self.chain(t, d, -2.0 * t * d)
    }
    /// The square, `self * self`.
    fn sq(self) -> Self {
        self * self
    }
    /// `f(args)` with its derivatives by the chain rule through `f`'s own
    /// derivatives in its `M` arguments (see [`Kernel`]).
    fn through<const M: usize, const K: usize>(f: &impl Kernel<M, K>, args: [Self; M])
        -> [Self; K];
}

/// A function of `M` arguments with `K` results, written once, generic over
/// the scalar, that [`Scalar::through`] differentiates in its own
/// `M`-dimensional argument space before chaining the result into the
/// caller's variables (preaccumulation). A kernel of few arguments, such as
/// the wind triangle's three, inside a function of many variables then costs
/// about what it costs with `M` variables instead of all of them; the
/// derivatives are the same, exact to round-off.
pub trait Kernel<const M: usize, const K: usize> {
    /// The function.
    fn eval<S: Scalar>(&self, args: [S; M]) -> [S; K];
}

impl Scalar for f64 {
    #[inline]
    fn cst(v: f64) -> Self {
        v
    }
    #[inline]
    fn through<const M: usize, const K: usize>(
        f: &impl Kernel<M, K>,
        args: [Self; M],
    ) -> [Self; K] {
        f.eval(args)
    }
    #[inline]
    fn re(&self) -> f64 {
        *self
    }
    #[inline]
    fn chain(self, f: f64, _df: f64, _d2f: f64) -> Self {
        f
    }
    #[inline]
    fn sin(self) -> Self {
        libm::sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        libm::cos(self)
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        libm::sincos(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        libm::sqrt(self)
    }
    #[inline]
    fn asin(self) -> Self {
        libm::asin(self)
    }
    #[inline]
    fn tanh(self) -> Self {
        libm::tanh(self)
    }
}

/// A first-order dual number in `N` directions: value and gradient.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const N: usize> {
    /// Value.
    pub v: f64,
    /// Gradient with respect to the `N` seeded variables.
    pub g: [f64; N],
}

impl<const N: usize> Dual<N> {
    /// The `i`-th independent variable with value `v` (gradient `e_i`);
    /// a constant if `i >= N`.
    pub fn var(v: f64, i: usize) -> Self {
        let mut g = [0.0; N];
        if let Some(gi) = g.get_mut(i) {
            *gi = 1.0;
        }
        Self { v, g }
    }
}

impl<const N: usize> Scalar for Dual<N> {
    #[inline]
    fn cst(v: f64) -> Self {
        Self { v, g: [0.0; N] }
    }
    fn through<const M: usize, const K: usize>(
        f: &impl Kernel<M, K>,
        args: [Self; M],
    ) -> [Self; K] {
        let inner: [Dual<M>; K] = f.eval(core::array::from_fn(|m| Dual::var(args[m].v, m)));
        inner.map(|fk| {
            let mut out = Self::cst(fk.v);
            for (d, arg) in fk.g.iter().zip(args.iter()) {
                if *d != 0.0 {
                    for (o, a) in out.g.iter_mut().zip(arg.g.iter()) {
                        *o += d * a;
                    }
                }
            }
            out
        })
    }
    #[inline]
    fn re(&self) -> f64 {
        self.v
    }
    #[inline]
    fn chain(self, f: f64, df: f64, _d2f: f64) -> Self {
        let mut g = self.g;
        for gi in g.iter_mut() {
            *gi *= df;
        }
        Self { v: f, g }
    }
}

impl<const N: usize> Add for Dual<N> {
    type Output = Self;
    #[inline]
    fn add(mut self, o: Self) -> Self {
        self.v += o.v;
        for (a, b) in self.g.iter_mut().zip(o.g.iter()) {
            *a += b;
        }
        self
    }
}
impl<const N: usize> Sub for Dual<N> {
    type Output = Self;
    #[inline]
    fn sub(mut self, o: Self) -> Self {
        self.v -= o.v;
        for (a, b) in self.g.iter_mut().zip(o.g.iter()) {
            *a -= b;
        }
        self
    }
}
impl<const N: usize> Mul for Dual<N> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        let mut g = [0.0; N];
        for ((gi, a), b) in g.iter_mut().zip(self.g.iter()).zip(o.g.iter()) {
            *gi = self.v * b + o.v * a;
        }
        Self { v: self.v * o.v, g }
    }
}
impl<const N: usize> Div for Dual<N> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        let r = 1.0 / o.v;
        self * o.chain(r, -r * r, 2.0 * r * r * r)
    }
}
impl<const N: usize> Neg for Dual<N> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        self * -1.0
    }
}
impl<const N: usize> Add<f64> for Dual<N> {
    type Output = Self;
    #[inline]
    fn add(mut self, o: f64) -> Self {
        self.v += o;
        self
    }
}
impl<const N: usize> Sub<f64> for Dual<N> {
    type Output = Self;
    #[inline]
    fn sub(mut self, o: f64) -> Self {
        self.v -= o;
        self
    }
}
impl<const N: usize> Mul<f64> for Dual<N> {
    type Output = Self;
    #[inline]
    fn mul(mut self, o: f64) -> Self {
        self.v *= o;
        for a in self.g.iter_mut() {
            *a *= o;
        }
        self
    }
}
impl<const N: usize> Div<f64> for Dual<N> {
    type Output = Self;
    #[inline]
    fn div(self, o: f64) -> Self {
        self * (1.0 / o)
    }
}

/// A second-order dual number in `N` directions: value, gradient and Hessian.
///
/// Only the upper triangle `h[i][j], i <= j` is maintained; read entries
/// through [`Dual2::hess`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual2<const N: usize> {
    /// Value.
    pub v: f64,
    /// Gradient.
    pub g: [f64; N],
    /// Hessian, upper triangle (`i <= j`) valid.
    pub h: [[f64; N]; N],
}

impl<const N: usize> Dual2<N> {
    /// The `i`-th independent variable with value `v`; a constant if `i >= N`.
    pub fn var(v: f64, i: usize) -> Self {
        let mut d = Self::cst(v);
        if let Some(gi) = d.g.get_mut(i) {
            *gi = 1.0;
        }
        d
    }
    /// Hessian entry `d2/(dy_i dy_j)` (symmetric; 0 out of range).
    pub fn hess(&self, i: usize, j: usize) -> f64 {
        let (a, b) = if i <= j { (i, j) } else { (j, i) };
        self.h.get(a).and_then(|r| r.get(b)).copied().unwrap_or(0.0)
    }
}

impl<const N: usize> Scalar for Dual2<N> {
    #[inline]
    fn cst(v: f64) -> Self {
        Self {
            v,
            g: [0.0; N],
            h: [[0.0; N]; N],
        }
    }
    fn through<const M: usize, const K: usize>(
        f: &impl Kernel<M, K>,
        args: [Self; M],
    ) -> [Self; K] {
        let inner: [Dual2<M>; K] = f.eval(core::array::from_fn(|m| Dual2::var(args[m].v, m)));
        inner.map(|fk| {
            // f_y = sum_m f_m y_m,  f_yy = sum_m f_m y_m'' + sum_ml f_ml y_m' y_l'^T
            let mut out = Self::cst(fk.v);
            for m in 0..M {
                let (d, arg) = (fk.g[m], &args[m]);
                if d != 0.0 {
                    for i in 0..N {
                        out.g[i] += d * arg.g[i];
                        for j in i..N {
                            out.h[i][j] += d * arg.h[i][j];
                        }
                    }
                }
                // t = sum_l f_ml y_l'
                let mut t = [0.0; N];
                for (l, other) in args.iter().enumerate() {
                    let c = fk.hess(m, l);
                    if c != 0.0 {
                        for (tj, gj) in t.iter_mut().zip(other.g.iter()) {
                            *tj += c * gj;
                        }
                    }
                }
                for i in 0..N {
                    let gi = arg.g[i];
                    if gi != 0.0 {
                        for j in i..N {
                            out.h[i][j] += gi * t[j];
                        }
                    }
                }
            }
            out
        })
    }
    #[inline]
    fn re(&self) -> f64 {
        self.v
    }
    #[inline]
    fn chain(self, f: f64, df: f64, d2f: f64) -> Self {
        let mut out = self;
        out.v = f;
        for i in 0..N {
            let gi = self.g[i];
            for j in i..N {
                out.h[i][j] = df * self.h[i][j] + d2f * gi * self.g[j];
            }
            out.g[i] = df * gi;
        }
        out
    }
}

impl<const N: usize> Add for Dual2<N> {
    type Output = Self;
    #[inline]
    fn add(mut self, o: Self) -> Self {
        self.v += o.v;
        for i in 0..N {
            self.g[i] += o.g[i];
            for j in i..N {
                self.h[i][j] += o.h[i][j];
            }
        }
        self
    }
}
impl<const N: usize> Sub for Dual2<N> {
    type Output = Self;
    #[inline]
    fn sub(mut self, o: Self) -> Self {
        self.v -= o.v;
        for i in 0..N {
            self.g[i] -= o.g[i];
            for j in i..N {
                self.h[i][j] -= o.h[i][j];
            }
        }
        self
    }
}
impl<const N: usize> Mul for Dual2<N> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        let mut out = Self::cst(self.v * o.v);
        for i in 0..N {
            let (ai, bi) = (self.g[i], o.g[i]);
            out.g[i] = self.v * bi + o.v * ai;
            for j in i..N {
                out.h[i][j] =
                    self.v * o.h[i][j] + o.v * self.h[i][j] + ai * o.g[j] + self.g[j] * bi;
            }
        }
        out
    }
}
impl<const N: usize> Div for Dual2<N> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        let r = 1.0 / o.v;
        self * o.chain(r, -r * r, 2.0 * r * r * r)
    }
}
impl<const N: usize> Neg for Dual2<N> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        self * -1.0
    }
}
impl<const N: usize> Add<f64> for Dual2<N> {
    type Output = Self;
    #[inline]
    fn add(mut self, o: f64) -> Self {
        self.v += o;
        self
    }
}
impl<const N: usize> Sub<f64> for Dual2<N> {
    type Output = Self;
    #[inline]
    fn sub(mut self, o: f64) -> Self {
        self.v -= o;
        self
    }
}
impl<const N: usize> Mul<f64> for Dual2<N> {
    type Output = Self;
    #[inline]
    fn mul(mut self, o: f64) -> Self {
        self.v *= o;
        for i in 0..N {
            self.g[i] *= o;
            for j in i..N {
                self.h[i][j] *= o;
            }
        }
        self
    }
}
impl<const N: usize> Div<f64> for Dual2<N> {
    type Output = Self;
    #[inline]
    fn div(self, o: f64) -> Self {
        self * (1.0 / o)
    }
}

/// A column colouring of a Jacobian's sparsity pattern for compressed
/// forward-mode differentiation (Curtis, Powell and Reid 1974): columns
/// that share no row may have the same colour, so seeding one dual direction
/// per colour (column `c` as [`Dual::var`]`(y_c, colour[c])`) gives every
/// row's whole gradient in `colours` directions instead of `C`: the entry
/// of row `j` and column `c` is the row's derivative in direction
/// `colour[c]`, for every `c` the row depends on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Colouring<const C: usize> {
    /// The colour (dual direction) of each column.
    pub colour: [usize; C],
    /// Number of colours used.
    pub colours: usize,
}

impl<const C: usize> Colouring<C> {
    /// Greedy colouring, column by column, of the pattern whose row `j`
    /// depends on the columns in the bit mask `rows[j]` (bit `c` is column
    /// `c`; `C <= 32`): each column takes the smallest colour that no
    /// column sharing a row with it has. A `const fn`, so that a colouring
    /// of a fixed pattern sizes dual numbers at compile time.
    pub const fn greedy(rows: &[u32]) -> Self {
        let mut colour = [0usize; C];
        let mut colours = 0;
        let mut c = 0;
        while c < C {
            // colours taken by the columns before c that share a row with it
            let mut taken = 0u64;
            let mut j = 0;
            while j < rows.len() {
                if rows[j] & (1 << c) != 0 {
                    let mut d = 0;
                    while d < c {
                        if rows[j] & (1 << d) != 0 {
                            taken |= 1 << colour[d];
                        }
                        d += 1;
                    }
                }
                j += 1;
            }
            let mut k = 0;
            while taken & (1 << k) != 0 {
                k += 1;
            }
            colour[c] = k;
            if k + 1 > colours {
                colours = k + 1;
            }
            c += 1;
        }
        Self { colour, colours }
    }

    /// Whether no row of `rows` depends on two columns of the same colour
    /// (what makes the compressed gradients exact).
    pub fn separates(&self, rows: &[u32]) -> bool {
        rows.iter().all(|&row| {
            (0..C).all(|a| {
                (a + 1..C).all(|b| {
                    row & (1 << a) == 0 || row & (1 << b) == 0 || self.colour[a] != self.colour[b]
                })
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f<S: Scalar>(x: S, y: S) -> S {
        (x * y).sin() + (x.sq() + 1.0).sqrt() / y + (x * 0.3).asin() - y.tanh() * x.cos()
    }

    #[test]
    fn dual2_matches_closed_form_derivatives() {
        let (x0, y0) = (0.7, 1.3);
        let d = f(Dual2::<2>::var(x0, 0), Dual2::<2>::var(y0, 1));
        assert!((d.v - f(x0, y0)).abs() < 1e-15);
        // central differences of the first derivative give the Hessian
        let h = 1e-5;
        let gx = |x: f64, y: f64| f(Dual::<2>::var(x, 0), Dual::<2>::var(y, 1)).g;
        for j in 0..2 {
            let (mut p, mut m) = ([x0, y0], [x0, y0]);
            p[j] += h;
            m[j] -= h;
            let (gp, gm) = (gx(p[0], p[1]), gx(m[0], m[1]));
            for i in 0..2 {
                let fd = (gp[i] - gm[i]) / (2.0 * h);
                assert!((fd - d.hess(i, j)).abs() < 1e-8, "{i}{j}");
            }
        }
        let g1 = gx(x0, y0);
        assert_eq!(g1, d.g);
    }

    #[test]
    fn greedy_colouring_separates_rows_and_compresses() {
        // a 4x5 pattern: an arrow (column 0 in every row) and a diagonal
        let rows = [0b00011, 0b00101, 0b01001, 0b10001];
        let c = Colouring::<5>::greedy(&rows);
        assert!(c.separates(&rows));
        assert_eq!(c.colours, 2);
        assert_eq!(c.colour, [0, 1, 1, 1, 1]);
        // a dense row needs one colour per column
        let dense = Colouring::<3>::greedy(&[0b111]);
        assert_eq!((dense.colours, dense.colour), (3, [0, 1, 2]));
        // and a colouring that merges two columns of a row is caught
        let bad = Colouring::<2> {
            colour: [0, 0],
            colours: 1,
        };
        assert!(!bad.separates(&[0b11]) && bad.separates(&[0b01, 0b10]));
    }

    /// Two results of three arguments, nonlinear in all of them.
    struct Test;
    impl Kernel<3, 2> for Test {
        fn eval<S: Scalar>(&self, [a, b, c]: [S; 3]) -> [S; 2] {
            [
                (a * b).sin() + c.sq() / (b + 3.0),
                (a.sq() + c * b + 2.0).sqrt(),
            ]
        }
    }

    /// The kernel's arguments as nonlinear functions of four variables, so
    /// that they carry gradients and Hessians of their own.
    fn args<S: Scalar>(y: [S; 4]) -> [S; 3] {
        [
            y[0] * y[1] + y[2].sin(),
            y[1].sq() - y[3],
            (y[0] + y[3]).cos() * y[2],
        ]
    }

    #[test]
    fn through_a_kernel_equals_differentiating_straight_through_it() {
        let y0 = [0.3, -0.7, 1.1, 0.4];
        let direct = Test.eval(args(core::array::from_fn(|i| Dual2::<4>::var(y0[i], i))));
        let chained = Dual2::through(
            &Test,
            args(core::array::from_fn(|i| Dual2::<4>::var(y0[i], i))),
        );
        let first = Dual::through(
            &Test,
            args(core::array::from_fn(|i| Dual::<4>::var(y0[i], i))),
        );
        let value = f64::through(&Test, args(y0));
        for k in 0..2 {
            assert_eq!(value[k], direct[k].v);
            assert!((chained[k].v - direct[k].v).abs() < 1e-15);
            for i in 0..4 {
                assert!(
                    (chained[k].g[i] - direct[k].g[i]).abs() < 1e-14,
                    "g {k} {i}"
                );
                assert!((first[k].g[i] - direct[k].g[i]).abs() < 1e-14, "g1 {k} {i}");
                for j in 0..4 {
                    let (a, b) = (chained[k].hess(i, j), direct[k].hess(i, j));
                    assert!(
                        (a - b).abs() < 1e-13 * (1.0 + b.abs()),
                        "h {k} {i} {j}: {a} vs {b}"
                    );
                }
            }
        }
        // and the chain rule is not vacuous here: the Hessians are dense
        assert!((0..4).all(|i| (0..4).all(|j| direct[0].hess(i, j) != 0.0)));
    }
}
