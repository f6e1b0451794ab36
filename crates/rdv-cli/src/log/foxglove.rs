//! Foxglove's message types as rdv writes them: typed, so a message is
//! serialised straight to its JSON bytes (the fields in the order of
//! Foxglove's schemas), with the frame conversions the 3D panel needs.
//!
//! Foxglove's 3D panel is right-handed with `z` up: positions go out in
//! East-North-Up and attitudes as forward-left-up bodies.

use serde::Serialize;

/// `foxglove.Time`: a log time split into seconds and nanoseconds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Timestamp {
    /// Whole seconds.
    pub sec: u64,
    /// Nanoseconds, 0 to 999,999,999.
    pub nsec: u64,
}

/// `foxglove.Vector3` (here a position in ENU, m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Vector3 {
    /// East \[m\].
    pub x: f64,
    /// North \[m\].
    pub y: f64,
    /// Up \[m\].
    pub z: f64,
}

/// `foxglove.Quaternion`: a rotation, unit norm.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Quaternion {
    /// `x` component.
    pub x: f64,
    /// `y` component.
    pub y: f64,
    /// `z` component.
    pub z: f64,
    /// Scalar part.
    pub w: f64,
}

/// `foxglove.FrameTransform`: a vehicle's pose in the `world` frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FrameTransform<'a> {
    /// The time of the pose.
    pub timestamp: Timestamp,
    /// Always `world`.
    pub parent_frame_id: &'a str,
    /// The vehicle's frame (`uav`, `ugv`).
    pub child_frame_id: &'a str,
    /// Position in ENU \[m\].
    pub translation: Vector3,
    /// Attitude of the forward-left-up body in ENU.
    pub rotation: Quaternion,
}

/// `foxglove.Pose`: a position and an orientation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Pose {
    /// Position \[m\].
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

/// The identity pose (the `world` frame itself).
pub const IDENTITY: Pose = Pose {
    position: Vector3 {
        x: 0.0,
        y: 0.0,
        z: 0.0,
    },
    orientation: Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    },
};

/// `foxglove.Color`: RGBA, each 0 to 1.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Color {
    /// Red.
    pub r: f64,
    /// Green.
    pub g: f64,
    /// Blue.
    pub b: f64,
    /// Opacity.
    pub a: f64,
}

impl Color {
    /// An opaque colour.
    pub const fn rgb(r: f64, g: f64, b: f64) -> Self {
        Self { r, g, b, a: 1.0 }
    }
}

/// An empty list of a primitive rdv does not draw.
pub type Nothing = [(); 0];

/// `foxglove.LinePrimitive` of type `LINE_STRIP` (0), one colour.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LineStrip {
    /// Always 0 (`LINE_STRIP`).
    #[serde(rename = "type")]
    pub kind: u8,
    /// Pose of the points' frame.
    pub pose: Pose,
    /// Width in pixels (with `scale_invariant`).
    pub thickness: f64,
    /// Whether `thickness` is in pixels.
    pub scale_invariant: bool,
    /// The points, ENU \[m\].
    pub points: Vec<Vector3>,
    /// The colour of the whole strip.
    pub color: Color,
    /// No per-point colours.
    pub colors: Nothing,
    /// No indices: the points in order.
    pub indices: Nothing,
}

impl LineStrip {
    /// A strip through `points` (ENU, m) in the world frame, 2 pixels wide.
    pub fn new(points: Vec<Vector3>, color: Color) -> Self {
        Self {
            kind: 0,
            pose: IDENTITY,
            thickness: 2.0,
            scale_invariant: true,
            points,
            color,
            colors: [],
            indices: [],
        }
    }
}

/// `foxglove.SpherePrimitive`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Sphere {
    /// Pose of the centre (ENU, m).
    pub pose: Pose,
    /// Diameters along each axis \[m\].
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

impl Sphere {
    /// A ball of diameter `size` \[m\] centred on `centre` (NED, m).
    pub fn at(centre: &[f64; 3], size: f64, color: Color) -> Self {
        Self {
            pose: Pose {
                position: enu(centre),
                ..IDENTITY
            },
            size: Vector3 {
                x: size,
                y: size,
                z: size,
            },
            color,
        }
    }
}

/// `foxglove.KeyValuePair`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KeyValue {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// `foxglove.SceneEntity` with the primitives rdv draws: spheres and
/// line strips, in the world frame, for ever.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SceneEntity {
    /// The time of the entity.
    pub timestamp: Timestamp,
    /// Always `world`.
    pub frame_id: &'static str,
    /// The entity's id (a later entity of the same id replaces it).
    pub id: &'static str,
    /// Zero: it lasts until replaced.
    pub lifetime: Timestamp,
    /// Not locked to its frame.
    pub frame_locked: bool,
    /// Named values shown with the entity.
    pub metadata: Vec<KeyValue>,
    /// None drawn.
    pub arrows: Nothing,
    /// None drawn.
    pub cubes: Nothing,
    /// The balls.
    pub spheres: Vec<Sphere>,
    /// None drawn.
    pub cylinders: Nothing,
    /// The line strips.
    pub lines: Vec<LineStrip>,
    /// None drawn.
    pub triangles: Nothing,
    /// None drawn.
    pub texts: Nothing,
    /// None drawn.
    pub models: Nothing,
}

impl SceneEntity {
    /// An entity `id` at time `t` \[s\] in the world frame, lasting until
    /// replaced, with no primitives yet.
    pub fn new(t: f64, id: &'static str) -> Self {
        Self {
            timestamp: stamp(t),
            frame_id: "world",
            id,
            lifetime: stamp(0.0),
            frame_locked: false,
            metadata: Vec::new(),
            arrows: [],
            cubes: [],
            spheres: Vec::new(),
            cylinders: [],
            lines: Vec::new(),
            triangles: [],
            texts: [],
            models: [],
        }
    }
}

/// `foxglove.SceneUpdate` with no deletions.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SceneUpdate {
    /// None: entities are replaced by id.
    pub deletions: Nothing,
    /// The entities.
    pub entities: Vec<SceneEntity>,
}

impl SceneUpdate {
    /// An update of `entities`.
    pub fn of(entities: Vec<SceneEntity>) -> Self {
        Self {
            deletions: [],
            entities,
        }
    }
}

/// Nanoseconds of a time `t` \[s\] (negative times are 0).
pub fn ns(t: f64) -> u64 {
    (t * 1e9).round().max(0.0) as u64
}

/// The Foxglove timestamp of a time `t` \[s\].
pub fn stamp(t: f64) -> Timestamp {
    let n = ns(t);
    Timestamp {
        sec: n / 1_000_000_000,
        nsec: n % 1_000_000_000,
    }
}

/// ENU point from NED \[m\].
pub fn enu(p: &[f64; 3]) -> Vector3 {
    Vector3 {
        x: p[1],
        y: p[0],
        z: -p[2],
    }
}

/// Quaternion of a forward-left-up body in ENU from NED heading, flight
/// path angle (nose up positive) and roll (right wing down positive) \[rad\].
pub fn attitude(heading: f64, flight_path: f64, roll: f64) -> Quaternion {
    let yaw = std::f64::consts::FRAC_PI_2 - heading;
    let (cy, sy) = ((0.5 * yaw).cos(), (0.5 * yaw).sin());
    let (cp, sp) = ((-0.5 * flight_path).cos(), (-0.5 * flight_path).sin());
    let (cr, sr) = ((0.5 * roll).cos(), (0.5 * roll).sin());
    // q = q_z(yaw) q_y(pitch) q_x(roll)
    Quaternion {
        x: cy * cp * sr - sy * sp * cr,
        y: cy * sp * cr + sy * cp * sr,
        z: sy * cp * cr - cy * sp * sr,
        w: cy * cp * cr + sy * sp * sr,
    }
}

/// A vehicle's transform from the world frame at time `t` \[s\], its
/// position `position` in NED \[m\].
pub fn transform<'a>(
    t: f64,
    child: &'a str,
    position: &[f64; 3],
    rotation: Quaternion,
) -> FrameTransform<'a> {
    FrameTransform {
        timestamp: stamp(t),
        parent_frame_id: "world",
        child_frame_id: child,
        translation: enu(position),
        rotation,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Level flight heading north is the identity rotated +90 deg about up;
    /// every attitude is a unit quaternion.
    #[test]
    fn attitudes_are_unit_quaternions_and_north_is_yaw_90() {
        let q = attitude(0.0, 0.0, 0.0);
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!((q.w - h).abs() < 1e-15 && (q.z - h).abs() < 1e-15);
        assert!(q.x.abs() < 1e-15 && q.y.abs() < 1e-15);
        for (a, b, c) in [(0.3, -0.1, 0.5), (-2.0, 0.2, -0.7), (3.1, 0.0, 1.2)] {
            let q = attitude(a, b, c);
            let n = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w;
            assert!((n - 1.0).abs() < 1e-14, "{n}");
        }
    }

    /// A transform's JSON has the keys of Foxglove's schema, in its order.
    #[test]
    fn a_transform_serialises_to_foxglove_keys() {
        let t = transform(1.25, "uav", &[1.0, 2.0, -3.0], attitude(0.0, 0.0, 0.0));
        let s = serde_json::to_string(&t).unwrap_or_default();
        assert!(s.starts_with(
            r#"{"timestamp":{"sec":1,"nsec":250000000},"parent_frame_id":"world","child_frame_id":"uav","translation":{"x":2.0,"y":1.0,"z":3.0},"rotation":{"x":"#
        ), "{s}");
    }
}
