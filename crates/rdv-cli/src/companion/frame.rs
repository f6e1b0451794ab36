//! Where the scenario sits in the vehicles' shared local NED frame
//! (docs/companion.md, "Frames"): the scenario's UGV path is placed with its
//! start (arc length 0) at the UGV's position and its initial heading along
//! the UGV's course at engagement. [`Placement`] is that rigid motion, a
//! rotation about the down axis and a horizontal translation; heights are
//! not moved (the local frame's `z = 0` is the ground the UGV drives on).

/// The rigid motion from the plan's frame (the scenario's NED) to the local
/// NED frame the autopilots report in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// The rotation about down \[rad\]: local heading = plan heading + `yaw`.
    pub yaw: f64,
    /// The plan frame's point that maps to `local_anchor` \[m, north, east\].
    pub plan_anchor: [f64; 2],
    /// The local point the anchor maps to \[m, north, east\].
    pub local_anchor: [f64; 2],
}

impl Placement {
    /// The placement that puts the path's start `path_start` (plan frame,
    /// heading `path_heading` \[rad\]) at the UGV's local position
    /// `ugv_position` heading `ugv_course` \[rad\].
    pub fn new(
        path_start: [f64; 2],
        path_heading: f64,
        ugv_position: [f64; 2],
        ugv_course: f64,
    ) -> Self {
        Self {
            yaw: ugv_course - path_heading,
            plan_anchor: path_start,
            local_anchor: ugv_position,
        }
    }

    /// A plan-frame vector \[north, east, down\] in the local frame.
    pub fn vector_to_local(&self, v: &[f64; 3]) -> [f64; 3] {
        let (c, s) = (libm::cos(self.yaw), libm::sin(self.yaw));
        [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]
    }

    /// A local-frame vector in the plan frame.
    pub fn vector_to_plan(&self, v: &[f64; 3]) -> [f64; 3] {
        let (c, s) = (libm::cos(self.yaw), libm::sin(self.yaw));
        [c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]]
    }

    /// A plan-frame point \[m, NED\] in the local frame.
    pub fn point_to_local(&self, p: &[f64; 3]) -> [f64; 3] {
        let d = [p[0] - self.plan_anchor[0], p[1] - self.plan_anchor[1], p[2]];
        let r = self.vector_to_local(&d);
        [
            r[0] + self.local_anchor[0],
            r[1] + self.local_anchor[1],
            r[2],
        ]
    }

    /// A local-frame point \[m, NED\] in the plan frame.
    pub fn point_to_plan(&self, p: &[f64; 3]) -> [f64; 3] {
        let d = [
            p[0] - self.local_anchor[0],
            p[1] - self.local_anchor[1],
            p[2],
        ];
        let r = self.vector_to_plan(&d);
        [r[0] + self.plan_anchor[0], r[1] + self.plan_anchor[1], r[2]]
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    /// The path's start lands on the UGV, its heading on the UGV's course,
    /// and the two maps are inverse rigid motions (distances kept).
    #[test]
    fn placement_puts_the_start_on_the_ugv_and_inverts() {
        let pl = Placement::new([3.0, -2.0], 0.4, [100.0, 50.0], 2.0);
        let start = pl.point_to_local(&[3.0, -2.0, 0.0]);
        assert!((start[0] - 100.0).abs() < 1e-12 && (start[1] - 50.0).abs() < 1e-12);
        // a unit step along the plan heading goes along the UGV's course
        let step = pl.vector_to_local(&[libm::cos(0.4), libm::sin(0.4), 0.0]);
        assert!((step[0] - libm::cos(2.0)).abs() < 1e-12);
        assert!((step[1] - libm::sin(2.0)).abs() < 1e-12);
        let p = [12.5, -7.25, -30.0];
        let q = [-4.0, 9.0, -1.0];
        let back = pl.point_to_plan(&pl.point_to_local(&p));
        for i in 0..3 {
            assert!((back[i] - p[i]).abs() < 1e-12);
        }
        let d = |a: [f64; 3], b: [f64; 3]| {
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        };
        let (lp, lq) = (pl.point_to_local(&p), pl.point_to_local(&q));
        assert!((d(lp, lq) - d(p, q)).abs() < 1e-12);
        assert_eq!(lp[2], p[2]);
    }
}
