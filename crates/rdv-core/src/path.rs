//! UGV paths (model.md §3): straight and arc segments, parametrised by arc length,
//! with curvature blended between segments by the C^2 smootherstep.
//!
//! The curvature `sigma(s)` \[1/m\], heading `chi_G(s)` \[rad\] and their
//! derivatives have closed forms; the inertial position `p_G(s)` (NED, m) is
//! integrated by Gauss-Legendre quadrature piece by piece. The path is
//! stored in fixed-size arrays: no allocation.

use crate::ad::Scalar;

/// Most segments a path can have.
pub const MAX_SEGMENTS: usize = 32;

/// One path segment (model.md §3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Segment {
    /// A straight of the given length \[m\].
    Straight {
        /// Length \[m\], positive.
        length: f64,
    },
    /// A circular arc.
    Arc {
        /// Radius \[m\], positive.
        radius: f64,
        /// Signed turn angle \[rad\]; positive turns right in NED (heading increases).
        angle: f64,
    },
}

impl Segment {
    /// Arc length of the segment \[m\].
    pub fn length(&self) -> f64 {
        match *self {
            Segment::Straight { length } => length,
            Segment::Arc { radius, angle } => radius * libm::fabs(angle),
        }
    }
    /// Curvature of the segment \[1/m\] (positive: right turn).
    pub fn curvature(&self) -> f64 {
        match *self {
            Segment::Straight { .. } => 0.0,
            Segment::Arc { radius, angle } => {
                if angle >= 0.0 {
                    1.0 / radius
                } else {
                    -1.0 / radius
                }
            }
        }
    }
}

/// Why a path could not be built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PathError {
    /// No segment given.
    Empty,
    /// More than [`MAX_SEGMENTS`] segments.
    TooManySegments(usize),
    /// Segment `index` has a non-finite or non-positive length, radius or angle.
    InvalidSegment {
        /// Index of the offending segment.
        index: usize,
    },
    /// The transition width is non-finite, negative, or longer than segment `index`.
    InvalidTransition {
        /// Index of the segment shorter than the transition.
        index: usize,
    },
    /// The start position or heading is not finite.
    InvalidStart,
}

/// A UGV path: segments with blended curvature (model.md §3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Path {
    /// Start position, north and east \[m\].
    pub origin: [f64; 2],
    /// Initial heading `chi_G0` \[rad\].
    pub heading0: f64,
    /// Curvature transition width `w` \[m\] (0: piecewise-constant curvature).
    pub transition: f64,
    segments: [Segment; MAX_SEGMENTS],
    /// Curvature of each segment \[1/m\].
    curvature: [f64; MAX_SEGMENTS],
    /// Arc length at which each segment starts \[m\].
    start: [f64; MAX_SEGMENTS],
    /// Heading at each segment's start as if the curvature were not
    /// blended \[rad\]: past a transition the blended heading equals it
    /// (the smootherstep is symmetric about the segment boundary).
    heading_start: [f64; MAX_SEGMENTS],
    /// Position of each segment's start relative to `origin` (north,
    /// east) \[m\], so that a position integrates one segment, not the path.
    offset: [[f64; 2]; MAX_SEGMENTS],
    count: usize,
    total: f64,
}

/// Smootherstep `H(xi) = 6 xi^5 - 15 xi^4 + 10 xi^3` on [0, 1], its two
/// derivatives, and its integral `int_0^xi H`, extended outside [0, 1] (model.md §3).
fn smootherstep(xi: f64) -> (f64, f64, f64, f64) {
    if xi <= 0.0 {
        (0.0, 0.0, 0.0, 0.0)
    } else if xi >= 1.0 {
        (1.0, 0.0, 0.0, xi - 0.5)
    } else {
        let x2 = xi * xi;
        let x3 = x2 * xi;
        let h = x3 * (10.0 + xi * (-15.0 + 6.0 * xi));
        let dh = 30.0 * x2 * (xi - 1.0) * (xi - 1.0);
        let d2h = 60.0 * xi * (1.0 + xi * (-3.0 + 2.0 * xi));
        let ih = x2 * x2 * (2.5 + xi * (-3.0 + xi));
        (h, dh, d2h, ih)
    }
}

/// Gauss-Legendre 8-point nodes and weights on [-1, 1].
const GL_X: [f64; 8] = [
    -0.960_289_856_497_536_3,
    -0.796_666_477_413_626_7,
    -0.525_532_409_916_329,
    -0.183_434_642_495_649_8,
    0.183_434_642_495_649_8,
    0.525_532_409_916_329,
    0.796_666_477_413_626_7,
    0.960_289_856_497_536_3,
];
const GL_W: [f64; 8] = [
    0.101_228_536_290_376_3,
    0.222_381_034_453_374_5,
    0.313_706_645_877_887_3,
    0.362_683_783_378_362,
    0.362_683_783_378_362,
    0.313_706_645_877_887_3,
    0.222_381_034_453_374_5,
    0.101_228_536_290_376_3,
];

impl Path {
    /// Builds a path from `segments`, starting at `origin` (north, east) \[m\]
    /// with heading `heading0` \[rad\], blending curvature over `transition` \[m\].
    ///
    /// The transition must not be longer than any segment (so the blended
    /// curvature never exceeds the segments' own).
    pub fn new(
        segments: &[Segment],
        origin: [f64; 2],
        heading0: f64,
        transition: f64,
    ) -> Result<Self, PathError> {
        if segments.is_empty() {
            return Err(PathError::Empty);
        }
        if segments.len() > MAX_SEGMENTS {
            return Err(PathError::TooManySegments(segments.len()));
        }
        if !(origin[0].is_finite() && origin[1].is_finite() && heading0.is_finite()) {
            return Err(PathError::InvalidStart);
        }
        let mut p = Path {
            origin,
            heading0,
            transition,
            segments: [Segment::Straight { length: 0.0 }; MAX_SEGMENTS],
            curvature: [0.0; MAX_SEGMENTS],
            start: [0.0; MAX_SEGMENTS],
            heading_start: [heading0; MAX_SEGMENTS],
            offset: [[0.0; 2]; MAX_SEGMENTS],
            count: segments.len(),
            total: 0.0,
        };
        let (mut s, mut chi) = (0.0, heading0);
        for (i, seg) in segments.iter().enumerate() {
            let ok = match *seg {
                Segment::Straight { length } => length.is_finite() && length > 0.0,
                Segment::Arc { radius, angle } => {
                    radius.is_finite() && radius > 0.0 && angle.is_finite() && angle != 0.0
                }
            };
            if !ok {
                return Err(PathError::InvalidSegment { index: i });
            }
            if !(transition.is_finite() && transition >= 0.0 && transition <= seg.length()) {
                return Err(PathError::InvalidTransition { index: i });
            }
            p.segments[i] = *seg;
            p.curvature[i] = seg.curvature();
            p.start[i] = s;
            p.heading_start[i] = chi;
            s += seg.length();
            chi += seg.curvature() * seg.length();
        }
        p.total = s;
        for i in 1..p.count {
            let d = p.displacement(p.start[i - 1], p.start[i]);
            let before = p.offset[i - 1];
            p.offset[i] = [before[0] + d[0], before[1] + d[1]];
        }
        Ok(p)
    }

    /// An endless straight line from `origin` with `heading0` (infallible).
    pub fn line(origin: [f64; 2], heading0: f64) -> Self {
        let mut segments = [Segment::Straight { length: 0.0 }; MAX_SEGMENTS];
        segments[0] = Segment::Straight { length: 1.0 };
        Path {
            origin,
            heading0,
            transition: 0.0,
            segments,
            curvature: [0.0; MAX_SEGMENTS],
            start: [0.0; MAX_SEGMENTS],
            heading_start: [heading0; MAX_SEGMENTS],
            offset: [[0.0; 2]; MAX_SEGMENTS],
            count: 1,
            total: 1.0,
        }
    }

    /// The segments.
    pub fn segments(&self) -> &[Segment] {
        self.segments.get(..self.count).unwrap_or(&[])
    }

    /// Total length of the segments \[m\]; the last segment continues beyond it.
    pub fn length(&self) -> f64 {
        self.total
    }

    /// Curvature blends: for each segment boundary `i >= 1`, its arc length
    /// `c_i` and the curvature jump `kappa_i - kappa_{i-1}`.
    fn blends(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        (1..self.count).filter_map(move |i| {
            let c = *self.start.get(i)?;
            let k1 = *self.curvature.get(i)?;
            let k0 = *self.curvature.get(i - 1)?;
            Some((c, k1 - k0))
        })
    }

    /// The segment arc length `s` \[m\] is on: the last one starting at or
    /// before it (the first for negative `s` or NaN, the last beyond the
    /// path's end, which it continues).
    fn segment_at(&self, s: f64) -> usize {
        if self.count <= 1 {
            return 0;
        }
        let starts = self.start.get(1..self.count).unwrap_or(&[]);
        starts.partition_point(|&c| c <= s)
    }

    /// The curvature blend whose transition window `|s - c| < w / 2`
    /// contains `s` on segment `i`, if any: its boundary `c`, the curvature
    /// jump there and `xi = (s - c) / w + 1/2` in (0, 1). Windows never
    /// overlap (the transition is no longer than any segment), so there is
    /// at most one: the right half of this segment's start's, or the left
    /// half of the next one's.
    fn blend_at(&self, i: usize, s: f64) -> Option<(f64, f64, f64)> {
        let w = self.transition;
        if w <= 0.0 || self.count <= 1 {
            return None;
        }
        let b = if s - self.start.get(i)? < 0.5 * w {
            i
        } else {
            i + 1
        };
        if b == 0 || b >= self.count {
            return None;
        }
        let c = *self.start.get(b)?;
        let xi = (s - c) / w + 0.5;
        if !(xi > 0.0 && xi < 1.0) {
            return None;
        }
        let jump = self.curvature.get(b)? - self.curvature.get(b - 1)?;
        Some((c, jump, xi))
    }

    /// Curvature `sigma(s)` \[1/m\] and its first two derivatives with respect
    /// to arc length (model.md §3): the segment's own curvature, blended by
    /// the smootherstep inside a transition window.
    pub fn curvature_derivatives(&self, s: f64) -> (f64, f64, f64) {
        let i = self.segment_at(s);
        let k = self.curvature.get(i).copied().unwrap_or(0.0);
        let Some((c, jump, xi)) = self.blend_at(i, s) else {
            return (k, 0.0, 0.0);
        };
        let w = self.transition;
        let (h, dh, d2h, _) = smootherstep(xi);
        let step = if s >= c { 1.0 } else { 0.0 };
        (k + jump * (h - step), jump * dh / w, jump * d2h / (w * w))
    }

    /// Heading `chi_G(s)` \[rad\] in closed form (model.md §3): the
    /// piecewise-constant curvature's heading on the segment, corrected
    /// inside a transition window by the blend's integral.
    pub fn heading_at(&self, s: f64) -> f64 {
        let i = self.segment_at(s);
        let c0 = self.start.get(i).copied().unwrap_or(0.0);
        let chi0 = self.heading_start.get(i).copied().unwrap_or(self.heading0);
        let k = self.curvature.get(i).copied().unwrap_or(0.0);
        let chi = chi0 + k * (s - c0);
        match self.blend_at(i, s) {
            Some((c, jump, xi)) => {
                let (_, _, _, ih) = smootherstep(xi);
                chi + jump * (self.transition * ih - (s - c).max(0.0))
            }
            None => chi,
        }
    }

    /// Curvature `sigma(s_G)` \[1/m\] as a generic scalar (exact derivatives).
    pub fn curvature<S: Scalar>(&self, s: S) -> S {
        let (k, dk, d2k) = self.curvature_derivatives(s.re());
        s.chain(k, dk, d2k)
    }

    /// Heading `chi_G(s_G)` \[rad\] as a generic scalar (exact derivatives:
    /// `dchi/ds = sigma`, `d2chi/ds2 = dsigma/ds`).
    pub fn heading<S: Scalar>(&self, s: S) -> S {
        self.curvature_and_heading(s).1
    }

    /// [`Self::curvature`] and [`Self::heading`] together, from one
    /// evaluation of the curvature's derivatives (the error dynamics need
    /// both).
    pub fn curvature_and_heading<S: Scalar>(&self, s: S) -> (S, S) {
        let (k, dk, d2k) = self.curvature_derivatives(s.re());
        (s.chain(k, dk, d2k), s.chain(self.heading_at(s.re()), k, dk))
    }

    /// Arc lengths where the curvature changes character (transition ends),
    /// within `(lo, hi)`, written to `out`; returns how many.
    fn breakpoints(&self, lo: f64, hi: f64, out: &mut [f64; 2 * MAX_SEGMENTS]) -> usize {
        let half = 0.5 * self.transition;
        let mut n = 0;
        for (c, _) in self.blends() {
            for b in [c - half, c + half] {
                if b > lo && b < hi {
                    if let Some(slot) = out.get_mut(n) {
                        *slot = b;
                        n += 1;
                    }
                }
            }
        }
        n
    }

    /// Inertial position `p_G(s)` (north, east) \[m\] of the point at arc
    /// length `s` (negative `s` extends the first segment backwards).
    pub fn position(&self, s: f64) -> [f64; 2] {
        let i = self.segment_at(s);
        let c = self.start.get(i).copied().unwrap_or(0.0);
        let o = self.offset.get(i).copied().unwrap_or([0.0, 0.0]);
        let d = self.displacement(c, s);
        [self.origin[0] + o[0] + d[0], self.origin[1] + o[1] + d[1]]
    }

    /// Displacement `p_G(b) - p_G(a)` (north, east) \[m\] along the path
    /// from arc length `a` to `b` \[m\], either way.
    pub fn displacement(&self, a: f64, b: f64) -> [f64; 2] {
        let (lo, hi, sign) = if b >= a { (a, b, 1.0) } else { (b, a, -1.0) };
        let mut bps = [0.0; 2 * MAX_SEGMENTS];
        let nb = self.breakpoints(lo, hi, &mut bps);
        let mut acc = [0.0, 0.0];
        let mut from = lo;
        for i in 0..=nb {
            let to = if i < nb { bps[i] } else { hi };
            let d = self.integrate_piece(from, to);
            acc[0] += d[0];
            acc[1] += d[1];
            from = to;
        }
        [sign * acc[0], sign * acc[1]]
    }

    /// `int_a^b (cos chi_G, sin chi_G) ds` over a piece where the curvature
    /// is smooth; subintervals keep the heading change per panel small.
    fn integrate_piece(&self, a: f64, b: f64) -> [f64; 2] {
        let len = b - a;
        if len.is_nan() || len <= 0.0 {
            return [0.0, 0.0];
        }
        let turn = libm::fabs(self.heading_at(b) - self.heading_at(a));
        let (_, dk_mid, _) = self.curvature_derivatives(0.5 * (a + b));
        let blending = dk_mid != 0.0;
        let panels = 1.0 + libm::ceil(turn / 0.05) + if blending { 4.0 } else { 0.0 };
        let panels = if panels.is_finite() {
            panels.min(100_000.0)
        } else {
            1.0
        };
        let n = panels as usize;
        let h = len / panels;
        let mut acc = [0.0, 0.0];
        for p in 0..n {
            let c = a + (p as f64 + 0.5) * h;
            for (x, w) in GL_X.iter().zip(GL_W.iter()) {
                let chi = self.heading_at(c + 0.5 * h * x);
                acc[0] += w * 0.5 * h * libm::cos(chi);
                acc[1] += w * 0.5 * h * libm::sin(chi);
            }
        }
        acc
    }
}

#[cfg(test)]
#[allow(clippy::indexing_slicing, clippy::unwrap_used)]
mod tests {
    use super::*;

    /// model.md §3's curvature and heading as the sums over every blend
    /// they are written as (what the path computed before it looked up the
    /// one blend that can be active).
    fn by_sums(p: &Path, s: f64) -> (f64, f64, f64, f64) {
        let w = p.transition;
        let (mut k, mut dk, mut d2k) = (p.curvature[0], 0.0, 0.0);
        let mut chi = p.heading0 + p.curvature[0] * s;
        for (c, jump) in p.blends() {
            if w > 0.0 {
                let (h, dh, d2h, i1) = smootherstep((s - c) / w + 0.5);
                let (_, _, _, i0) = smootherstep(-c / w + 0.5);
                k += jump * h;
                dk += jump * dh / w;
                d2k += jump * d2h / (w * w);
                chi += jump * w * (i1 - i0);
            } else if s >= c {
                k += jump;
                chi += jump * (s - c);
            }
        }
        (k, dk, d2k, chi)
    }

    /// Random paths of up to 32 segments (arcs of either sign, radii 20 to
    /// 400 m, straights 1 to 300 m) with transitions from 0 to the shortest
    /// segment.
    fn random_path(seed: &mut u64) -> Path {
        let mut uniform = |lo: f64, hi: f64| {
            *seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            lo + (hi - lo) * ((*seed >> 11) as f64 / (1u64 << 53) as f64)
        };
        let n = 1 + (uniform(0.0, 32.0) as usize).min(31);
        let mut segs = [Segment::Straight { length: 1.0 }; MAX_SEGMENTS];
        for seg in segs.iter_mut().take(n) {
            *seg = if uniform(0.0, 1.0) < 0.5 {
                Segment::Straight {
                    length: uniform(1.0, 300.0),
                }
            } else {
                let angle = uniform(0.01, 3.0) * if uniform(0.0, 1.0) < 0.5 { -1.0 } else { 1.0 };
                Segment::Arc {
                    radius: uniform(20.0, 400.0),
                    angle,
                }
            };
        }
        let shortest = segs[..n]
            .iter()
            .map(Segment::length)
            .fold(f64::INFINITY, f64::min);
        let w = if uniform(0.0, 1.0) < 0.2 {
            0.0
        } else {
            uniform(0.0, shortest)
        };
        Path::new(
            &segs[..n],
            [uniform(-100.0, 100.0), 0.0],
            uniform(-3.0, 3.0),
            w,
        )
        .unwrap()
    }

    #[test]
    fn the_one_active_blend_gives_the_sums_over_every_blend() {
        let mut seed = 3;
        for _ in 0..200 {
            let p = random_path(&mut seed);
            let (w, end) = (p.transition, p.length());
            let mut samples = [0.0; 400];
            for (j, x) in samples.iter_mut().enumerate() {
                *x = -20.0 + (end + 40.0) * j as f64 / 399.0;
            }
            // and the boundaries and window edges themselves
            let edges = p.segments().len();
            let at = (1..edges).flat_map(|b| {
                let c = p.start[b];
                [c, c - 0.5 * w, c + 0.5 * w, c - 0.25 * w, c + 0.25 * w]
            });
            for s in samples.into_iter().chain(at) {
                let (k, dk, d2k) = p.curvature_derivatives(s);
                let (rk, rdk, rd2k, rchi) = by_sums(&p, s);
                assert!((k - rk).abs() <= 1e-14, "s {s}: curvature {k} vs {rk}");
                assert!(
                    (dk - rdk).abs() <= 1e-12 * rdk.abs().max(1e-3),
                    "s {s}: {dk} vs {rdk}"
                );
                assert!(
                    (d2k - rd2k).abs() <= 1e-12 * rd2k.abs().max(1e-3),
                    "s {s}: {d2k} vs {rd2k}"
                );
                let chi = p.heading_at(s);
                assert!(
                    (chi - rchi).abs() <= 1e-11,
                    "s {s}: heading {chi} vs {rchi}"
                );
            }
        }
    }

    #[test]
    fn positions_from_the_segment_start_equal_the_integral_from_the_origin() {
        let mut seed = 5;
        for _ in 0..40 {
            let p = random_path(&mut seed);
            for j in 0..50 {
                let s = -10.0 + (p.length() + 20.0) * j as f64 / 49.0;
                let q = p.position(s);
                let d = p.displacement(0.0, s);
                let r = [p.origin[0] + d[0], p.origin[1] + d[1]];
                let err = (q[0] - r[0]).abs().max((q[1] - r[1]).abs());
                assert!(err <= 1e-9 * (1.0 + s.abs()), "s {s}: {q:?} vs {r:?}");
            }
        }
    }

    #[test]
    fn smootherstep_integral_is_consistent() {
        let (_, _, _, i1) = smootherstep(1.0);
        assert!((i1 - 0.5).abs() < 1e-15);
        let n = 2000;
        let mut q = 0.0;
        for k in 0..n {
            let x = (k as f64 + 0.5) / n as f64;
            q += smootherstep(x).0 / n as f64;
        }
        assert!((q - 0.5).abs() < 1e-7);
    }
}
