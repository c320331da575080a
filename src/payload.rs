//! Everything that crosses a process boundary: one module, `#[repr(C)]`, iceoryx2
//! `ZeroCopySend`, plus the checks a receiver runs before trusting a message.
//!
//! Every message is `FrameHeader` (the iceoryx2 user header) + a slice of one element type:
//!
//! | topic              | element        | slice length                          |
//! |--------------------|----------------|---------------------------------------|
//! | `pose`             | `PosePayload`  | tracked bodies (1..=6; 0 = end of stream) |
//! | `body`             | `BodyPayload`  | avatars (1..=6; 0 = end of stream)    |
//! | `garment`          | `f32`          | 3·vertices positions, then 2·triangles strain (η1, η2) |
//! | `garment-topology` | `u32`          | the [`AvatarDescriptor`] ([`AVATAR_WORDS`] words), then 3·triangles vertex indices (sent once, kept as history) |
//!
//! Quaternions are stored x y z w. Positions are metres, Y up (the crate's convention).
//! Timestamps in `StageStamps` are CLOCK_MONOTONIC nanoseconds, comparable across processes.

use iceoryx2::prelude::ZeroCopySend;

use crate::skeleton::joints::JOINT_COUNT;

/// "TRYN": first field of every header, so garbage is recognised before anything else.
pub const MAGIC: u32 = u32::from_le_bytes(*b"TRYN");
/// Bumped whenever any type in this module changes layout or meaning.
pub const LAYOUT_VERSION: u32 = 2;
/// Kinect v2 tracks up to six bodies.
pub const MAX_BODIES: usize = 6;
/// Header flag: the stream ends here; the slice is empty.
pub const FLAG_END_OF_STREAM: u32 = 1;
/// Anything farther than this from the origin is not a person in a room (metres).
pub const MAX_ABS_COORD: f32 = 1.0e3;

/// Kinect tracking state of one joint.
pub const TRACKING_NOT_TRACKED: u8 = 0;
pub const TRACKING_INFERRED: u8 = 1;
pub const TRACKING_TRACKED: u8 = 2;

/// Monotonic time at which each stage touched the frame (ns, CLOCK_MONOTONIC; 0 = not yet).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
pub struct StageStamps {
    /// capture read the sample from the sensor / recording
    pub captured_ns: u64,
    /// capture handed it to the transport (after cleaning)
    pub capture_published_ns: u64,
    /// sim took it from the transport
    pub sim_received_ns: u64,
    /// sim finished retarget + skin + cloth + strain for it
    pub sim_done_ns: u64,
    /// sim handed body and garment to the transport
    pub sim_published_ns: u64,
    /// render took the garment frame from the transport
    pub render_received_ns: u64,
    /// render finished drawing it
    pub rendered_ns: u64,
}

/// The iceoryx2 user header of every message on every topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("tryon.FrameHeader.v1")]
pub struct FrameHeader {
    /// `MAGIC`
    pub magic: u32,
    /// `LAYOUT_VERSION`
    pub layout_version: u32,
    /// Capture's frame number; sim and render keep it, so a frame is followed end to end.
    pub sequence: u64,
    /// The sample's own timestamp on the recording / sensor timeline (ns). The sim's `dt`
    /// comes from differences of this, so results do not depend on wall-clock jitter.
    pub capture_time_ns: u64,
    pub stamps: StageStamps,
    /// Number of slice elements that follow (checked against the received slice).
    pub element_count: u32,
    /// `FLAG_*` bits.
    pub flags: u32,
    /// Bodies in a pose / body message.
    pub body_count: u32,
    /// Garment vertices (garment and topology messages).
    pub vertex_count: u32,
    /// Garment triangles (garment and topology messages).
    pub triangle_count: u32,
    pub _reserved: u32,
    /// Which triangle list a garment frame belongs to (`topology_id` of the topology message).
    pub topology_id: u64,
}

impl Default for FrameHeader {
    fn default() -> Self {
        Self {
            magic: MAGIC,
            layout_version: LAYOUT_VERSION,
            sequence: 0,
            capture_time_ns: 0,
            stamps: StageStamps::default(),
            element_count: 0,
            flags: 0,
            body_count: 0,
            vertex_count: 0,
            triangle_count: 0,
            _reserved: 0,
            topology_id: 0,
        }
    }
}

impl FrameHeader {
    pub fn is_end_of_stream(&self) -> bool {
        self.flags & FLAG_END_OF_STREAM != 0
    }
}

/// One tracked body as the capture process publishes it (Kinect v2 joint order).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("tryon.PosePayload.v1")]
pub struct PosePayload {
    /// Sensor's body id (stable while the person stays tracked).
    pub body_id: u64,
    /// Joint positions, metres, Y up.
    pub positions: [[f32; 3]; JOINT_COUNT],
    /// Joint orientations, quaternion x y z w; meaningful where `orientation_valid[j] == 1`.
    pub orientations: [[f32; 4]; JOINT_COUNT],
    /// `TRACKING_*` per joint.
    pub tracking: [u8; JOINT_COUNT],
    /// 1 where the stream carries an orientation for the joint (Kinect leaves have none).
    pub orientation_valid: [u8; JOINT_COUNT],
    pub _reserved: [u8; 2],
}

impl Default for PosePayload {
    fn default() -> Self {
        Self {
            body_id: 0,
            positions: [[0.0; 3]; JOINT_COUNT],
            orientations: [[0.0, 0.0, 0.0, 1.0]; JOINT_COUNT],
            tracking: [TRACKING_NOT_TRACKED; JOINT_COUNT],
            orientation_valid: [0; JOINT_COUNT],
            _reserved: [0; 2],
        }
    }
}

impl PosePayload {
    /// Builds a pose from glam values; `orientations: None` for position-only streams.
    pub fn from_joints(
        body_id: u64,
        positions: &[glam::Vec3; JOINT_COUNT],
        orientations: Option<&[Option<glam::Quat>; JOINT_COUNT]>,
        tracking: &[u8; JOINT_COUNT],
    ) -> Self {
        let mut p = Self {
            body_id,
            tracking: *tracking,
            ..Self::default()
        };
        for j in 0..JOINT_COUNT {
            p.positions[j] = positions[j].to_array();
            if let Some(Some(q)) = orientations.map(|o| o[j]) {
                p.orientations[j] = q.to_array();
                p.orientation_valid[j] = 1;
            }
        }
        p
    }

    pub fn position(&self, j: usize) -> glam::Vec3 {
        glam::Vec3::from_array(self.positions[j])
    }

    /// `None` where the stream has no orientation for joint `j`.
    pub fn orientation(&self, j: usize) -> Option<glam::Quat> {
        (self.orientation_valid[j] == 1).then(|| glam::Quat::from_array(self.orientations[j]))
    }
}

/// One avatar pose as skeleton retargeting produces it: world transforms of the 25 joints.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("tryon.BodyPayload.v1")]
pub struct BodyPayload {
    pub body_id: u64,
    /// World joint positions, metres.
    pub world_positions: [[f32; 3]; JOINT_COUNT],
    /// World joint rotations (rest → posed), quaternion x y z w.
    pub world_rotations: [[f32; 4]; JOINT_COUNT],
    pub _reserved: u32,
}

impl Default for BodyPayload {
    fn default() -> Self {
        Self {
            body_id: 0,
            world_positions: [[0.0; 3]; JOINT_COUNT],
            world_rotations: [[0.0, 0.0, 0.0, 1.0]; JOINT_COUNT],
            _reserved: 0,
        }
    }
}

impl BodyPayload {
    pub fn from_joints(
        body_id: u64,
        positions: &[glam::Vec3; JOINT_COUNT],
        rotations: &[glam::Quat; JOINT_COUNT],
    ) -> Self {
        let mut b = Self {
            body_id,
            ..Self::default()
        };
        for j in 0..JOINT_COUNT {
            b.world_positions[j] = positions[j].to_array();
            b.world_rotations[j] = rotations[j].to_array();
        }
        b
    }

    pub fn position(&self, j: usize) -> glam::Vec3 {
        glam::Vec3::from_array(self.world_positions[j])
    }

    pub fn rotation(&self, j: usize) -> glam::Quat {
        glam::Quat::from_array(self.world_rotations[j])
    }
}

/// The avatar whose joint transforms the `body` topic carries: sent at the head of the
/// topology message, so a renderer builds the same avatar as the sim without being told
/// (no scene or measurement flags to match between processes).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("tryon.AvatarDescriptor.v1")]
pub struct AvatarDescriptor {
    /// Body measurements, metres: height, chest, waist, hip, shoulder, arm, leg, neck.
    pub measurements: [f32; 8],
    /// The vertex count asked of the parametric avatar mesh.
    pub body_vertices: u32,
    /// The rest pose of its arms: 0 = A, 1 = T, 2 = relaxed.
    pub rest_pose: u32,
    /// The strain limits (η − 1) the stress map is drawn against: lower, upper.
    pub strain_limit: [f32; 2],
}

/// Words (`u32`) of an [`AvatarDescriptor`] at the head of a topology message.
pub const AVATAR_WORDS: usize = std::mem::size_of::<AvatarDescriptor>() / 4;

impl AvatarDescriptor {
    pub fn new(
        m: &crate::measurements::Measurements,
        body_vertices: usize,
        rest_pose: crate::measurements::RestPose,
        strain_limit: [f32; 2],
    ) -> Self {
        use crate::measurements::RestPose;
        AvatarDescriptor {
            measurements: [
                m.height, m.chest, m.waist, m.hip, m.shoulder, m.arm, m.leg, m.neck,
            ],
            body_vertices: body_vertices.min(u32::MAX as usize) as u32,
            rest_pose: match rest_pose {
                RestPose::A => 0,
                RestPose::T => 1,
                RestPose::Relaxed => 2,
            },
            strain_limit,
        }
    }

    pub fn measurements(&self) -> crate::measurements::Measurements {
        let [height, chest, waist, hip, shoulder, arm, leg, neck] = self.measurements;
        crate::measurements::Measurements {
            height,
            chest,
            waist,
            hip,
            shoulder,
            arm,
            leg,
            neck,
        }
    }

    pub fn rest_pose(&self) -> crate::measurements::RestPose {
        use crate::measurements::RestPose;
        match self.rest_pose {
            1 => RestPose::T,
            2 => RestPose::Relaxed,
            _ => RestPose::A,
        }
    }
}

impl Default for AvatarDescriptor {
    /// The standard body, 6,000 vertices, A pose, ±10%.
    fn default() -> Self {
        use crate::measurements::{Measurements, Preset, RestPose};
        AvatarDescriptor::new(
            &Measurements::preset(Preset::Standard),
            6000,
            RestPose::A,
            [-0.1, 0.1],
        )
    }
}

/// A received garment frame, borrowed from the `[f32]` slice (no copy).
#[derive(Debug, Clone, Copy)]
pub struct GarmentView<'a> {
    pub positions: &'a [[f32; 3]],
    /// Per-triangle principal strains (η1 stretch, η2 compression).
    pub strain: &'a [[f32; 2]],
}

impl<'a> GarmentView<'a> {
    /// Splits a garment slice laid out as the module doc says. Call `validate_garment` first.
    pub fn split(data: &'a [f32], vertices: usize, triangles: usize) -> Option<Self> {
        if data.len() != 3 * vertices + 2 * triangles {
            return None;
        }
        let (p, s) = data.split_at(3 * vertices);
        Some(Self {
            positions: bytemuck::cast_slice(p),
            strain: bytemuck::cast_slice(s),
        })
    }
}

/// A garment frame owned by the receiver (tests, recording).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GarmentFrame {
    pub positions: Vec<[f32; 3]>,
    pub strain: Vec<[f32; 2]>,
}

impl GarmentFrame {
    pub fn from_view(v: &GarmentView<'_>) -> Self {
        Self {
            positions: v.positions.to_vec(),
            strain: v.strain.to_vec(),
        }
    }
}

/// Slice length of a garment frame of `vertices` vertices and `triangles` triangles: what
/// the sim publisher is sized with at start-up (`initial_max_slice_len`).
pub fn garment_slice_len(vertices: usize, triangles: usize) -> usize {
    3 * vertices + 2 * triangles
}

/// Stable id of a triangle list (FNV-1a over the vertex count and indices).
pub fn topology_id(vertex_count: usize, triangles: &[[u32; 3]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: u32| {
        for b in x.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    eat(vertex_count as u32);
    for t in triangles {
        t.iter().for_each(|&i| eat(i));
    }
    h
}

/// CLOCK_MONOTONIC in nanoseconds: the same clock in every process on this machine.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Why a received message was rejected. `topic` names the stream, `sequence` the frame.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PayloadError {
    #[error("{topic} frame {sequence}: bad magic {found:#010x} (not a tryon message)")]
    BadMagic {
        topic: &'static str,
        sequence: u64,
        found: u32,
    },
    #[error(
        "{topic} frame {sequence}: payload layout version {found}, this build reads {expected}"
    )]
    LayoutVersion {
        topic: &'static str,
        sequence: u64,
        found: u32,
        expected: u32,
    },
    #[error("{topic} frame {sequence}: {field} is {found}, expected {expected}")]
    Count {
        topic: &'static str,
        sequence: u64,
        field: &'static str,
        found: usize,
        expected: String,
    },
    #[error("{topic} frame {sequence}: {field}[{index}] is not finite or out of range")]
    Value {
        topic: &'static str,
        sequence: u64,
        field: &'static str,
        index: usize,
    },
}

pub type Result<T> = std::result::Result<T, PayloadError>;

fn check_header(topic: &'static str, h: &FrameHeader, slice_len: usize) -> Result<()> {
    let sequence = h.sequence;
    if h.magic != MAGIC {
        return Err(PayloadError::BadMagic {
            topic,
            sequence,
            found: h.magic,
        });
    }
    if h.layout_version != LAYOUT_VERSION {
        return Err(PayloadError::LayoutVersion {
            topic,
            sequence,
            found: h.layout_version,
            expected: LAYOUT_VERSION,
        });
    }
    count(
        topic,
        h,
        "slice length",
        slice_len,
        h.element_count as usize,
    )?;
    if h.is_end_of_stream() {
        count(topic, h, "end-of-stream slice length", slice_len, 0)?;
    }
    Ok(())
}

fn count(
    topic: &'static str,
    h: &FrameHeader,
    field: &'static str,
    found: usize,
    expected: usize,
) -> Result<()> {
    if found == expected {
        return Ok(());
    }
    Err(PayloadError::Count {
        topic,
        sequence: h.sequence,
        field,
        found,
        expected: expected.to_string(),
    })
}

fn bodies_in_range(topic: &'static str, h: &FrameHeader, n: usize) -> Result<()> {
    count(topic, h, "body_count", h.body_count as usize, n)?;
    if h.is_end_of_stream() || (1..=MAX_BODIES).contains(&n) {
        return Ok(());
    }
    Err(PayloadError::Count {
        topic,
        sequence: h.sequence,
        field: "bodies",
        found: n,
        expected: format!("1..={MAX_BODIES}"),
    })
}

fn finite_coords(
    topic: &'static str,
    h: &FrameHeader,
    field: &'static str,
    v: &[f32],
    limit: f32,
) -> Result<()> {
    match v.iter().position(|x| !(x.is_finite() && x.abs() <= limit)) {
        None => Ok(()),
        Some(index) => Err(PayloadError::Value {
            topic,
            sequence: h.sequence,
            field,
            index,
        }),
    }
}

fn unit_quats(
    topic: &'static str,
    h: &FrameHeader,
    field: &'static str,
    q: &[[f32; 4]],
    valid: impl Fn(usize) -> bool,
) -> Result<()> {
    for (index, q) in q.iter().enumerate() {
        let n2: f32 = q.iter().map(|c| c * c).sum();
        if valid(index) && !(n2.is_finite() && (0.81..=1.21).contains(&n2)) {
            return Err(PayloadError::Value {
                topic,
                sequence: h.sequence,
                field,
                index,
            });
        }
    }
    Ok(())
}

/// Checks a received pose message (header + bodies).
pub fn validate_pose(h: &FrameHeader, bodies: &[PosePayload]) -> Result<()> {
    const T: &str = "pose";
    check_header(T, h, bodies.len())?;
    bodies_in_range(T, h, bodies.len())?;
    for b in bodies {
        finite_coords(T, h, "positions", b.positions.as_flattened(), MAX_ABS_COORD)?;
        if let Some(index) = b.tracking.iter().position(|&t| t > TRACKING_TRACKED) {
            return Err(PayloadError::Value {
                topic: T,
                sequence: h.sequence,
                field: "tracking",
                index,
            });
        }
        if let Some(index) = b.orientation_valid.iter().position(|&v| v > 1) {
            return Err(PayloadError::Value {
                topic: T,
                sequence: h.sequence,
                field: "orientation_valid",
                index,
            });
        }
        unit_quats(T, h, "orientations", &b.orientations, |j| {
            b.orientation_valid[j] == 1
        })?;
    }
    Ok(())
}

/// Checks a received step announcement (`sim-step-started`: a header, no data).
pub fn validate_step_started(h: &FrameHeader, data: &[u32]) -> Result<()> {
    check_header("sim-step-started", h, data.len())?;
    count("sim-step-started", h, "slice length", data.len(), 0)
}

/// Checks a received body message.
pub fn validate_body(h: &FrameHeader, bodies: &[BodyPayload]) -> Result<()> {
    const T: &str = "body";
    check_header(T, h, bodies.len())?;
    bodies_in_range(T, h, bodies.len())?;
    for b in bodies {
        let p = b.world_positions.as_flattened();
        finite_coords(T, h, "world_positions", p, MAX_ABS_COORD)?;
        unit_quats(T, h, "world_rotations", &b.world_rotations, |_| true)?;
    }
    Ok(())
}

/// Checks a received garment frame against the topology the receiver holds
/// (`vertices`, `triangles`, `topology_id` from the topology message).
pub fn validate_garment(
    h: &FrameHeader,
    data: &[f32],
    vertices: usize,
    triangles: usize,
    topology: u64,
) -> Result<()> {
    const T: &str = "garment";
    check_header(T, h, data.len())?;
    if h.is_end_of_stream() {
        return Ok(());
    }
    count(T, h, "vertex_count", h.vertex_count as usize, vertices)?;
    count(T, h, "triangle_count", h.triangle_count as usize, triangles)?;
    let len = garment_slice_len(vertices, triangles);
    count(
        T,
        h,
        "slice length (3·vertices + 2·triangles)",
        data.len(),
        len,
    )?;
    if h.topology_id != topology {
        return Err(PayloadError::Count {
            topic: T,
            sequence: h.sequence,
            field: "topology_id",
            found: h.topology_id as usize,
            expected: topology.to_string(),
        });
    }
    let (p, s) = data.split_at(3 * vertices);
    finite_coords(T, h, "positions", p, MAX_ABS_COORD)?;
    finite_coords(T, h, "strain", s, 1.0e3)
}

/// Checks a received triangle list; returns it as index triples.
/// The topology message's slice: the avatar descriptor, then the triangles.
pub fn topology_slice(avatar: &AvatarDescriptor, triangles: &[[u32; 3]]) -> Vec<u32> {
    let mut v = Vec::with_capacity(AVATAR_WORDS + 3 * triangles.len());
    v.extend_from_slice(bytemuck::cast_slice(std::slice::from_ref(avatar)));
    v.extend_from_slice(triangles.as_flattened());
    v
}

/// Checks a topology message: its header, an avatar descriptor a renderer can build
/// (measurements [`crate::measurements::Measurements::validate`] accepts, 100..=200,000
/// vertices, a known rest pose, strain limits lower < 0 < upper), and triangles within
/// the vertices with the `topology_id` they hash to.
pub fn validate_topology<'a>(
    h: &FrameHeader,
    data: &'a [u32],
) -> Result<(AvatarDescriptor, &'a [[u32; 3]])> {
    const T: &str = "garment-topology";
    check_header(T, h, data.len())?;
    let tris = h.triangle_count as usize;
    count(
        T,
        h,
        "slice length (avatar words + 3·triangles)",
        data.len(),
        AVATAR_WORDS + 3 * tris,
    )?;
    let (head, data) = data.split_at(AVATAR_WORDS);
    let avatar: AvatarDescriptor = bytemuck::pod_read_unaligned(bytemuck::cast_slice(head));
    let bad = |field: &'static str, index: usize| PayloadError::Value {
        topic: T,
        sequence: h.sequence,
        field,
        index,
    };
    if let Some(i) = avatar.measurements.iter().position(|v| !v.is_finite()) {
        return Err(bad("avatar.measurements", i));
    }
    if avatar.measurements().validate().is_err() {
        return Err(bad("avatar.measurements", 0));
    }
    if !(100..=200_000).contains(&avatar.body_vertices) {
        return Err(bad("avatar.body_vertices", 0));
    }
    if avatar.rest_pose > 2 {
        return Err(bad("avatar.rest_pose", 0));
    }
    let [lo, hi] = avatar.strain_limit;
    if !(lo.is_finite() && hi.is_finite() && lo < 0.0 && hi > 0.0) {
        return Err(bad("avatar.strain_limit", 0));
    }
    if let Some(index) = data.iter().position(|&i| i >= h.vertex_count) {
        return Err(PayloadError::Value {
            topic: T,
            sequence: h.sequence,
            field: "indices",
            index,
        });
    }
    let t: &[[u32; 3]] = bytemuck::cast_slice(data);
    let id = topology_id(h.vertex_count as usize, t);
    if id != h.topology_id {
        return Err(PayloadError::Count {
            topic: T,
            sequence: h.sequence,
            field: "topology_id",
            found: h.topology_id as usize,
            expected: id.to_string(),
        });
    }
    Ok((avatar, t))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose_header(n: usize) -> FrameHeader {
        FrameHeader {
            element_count: n as u32,
            body_count: n as u32,
            ..FrameHeader::default()
        }
    }

    #[test]
    fn layouts_are_fixed_and_padding_free() {
        assert_eq!(std::mem::size_of::<StageStamps>(), 56);
        assert_eq!(std::mem::size_of::<FrameHeader>(), 8 + 16 + 56 + 24 + 8);
        assert_eq!(
            std::mem::size_of::<PosePayload>(),
            8 + 300 + 400 + 25 + 25 + 2
        );
        assert_eq!(std::mem::size_of::<BodyPayload>(), 8 + 300 + 400 + 4);
        assert_eq!(std::mem::size_of::<AvatarDescriptor>(), 32 + 4 + 4 + 8);
    }

    #[test]
    fn a_good_pose_passes_and_a_nan_joint_is_named() {
        let mut b = PosePayload {
            tracking: [TRACKING_TRACKED; JOINT_COUNT],
            ..PosePayload::default()
        };
        let h = pose_header(1);
        assert_eq!(validate_pose(&h, &[b]), Ok(()));
        b.positions[7][1] = f32::NAN;
        let e = validate_pose(&h, &[b]).unwrap_err();
        assert!(e.to_string().contains("positions[22]"), "{e}");
    }

    #[test]
    fn a_wrong_layout_version_is_rejected_before_the_data_is_read() {
        let h = FrameHeader {
            layout_version: 99,
            ..pose_header(1)
        };
        let e = validate_pose(&h, &[PosePayload::default()]).unwrap_err();
        assert!(matches!(e, PayloadError::LayoutVersion { found: 99, .. }));
        let h = FrameHeader {
            magic: 0,
            ..pose_header(1)
        };
        assert!(matches!(
            validate_pose(&h, &[PosePayload::default()]),
            Err(PayloadError::BadMagic { .. })
        ));
    }

    #[test]
    fn a_step_announcement_is_a_bare_good_header() {
        let h = pose_header(0);
        assert_eq!(validate_step_started(&h, &[]), Ok(()));
        assert!(validate_step_started(&pose_header(1), &[7]).is_err());
        let bad = FrameHeader {
            magic: 0,
            ..pose_header(0)
        };
        assert!(matches!(
            validate_step_started(&bad, &[]),
            Err(PayloadError::BadMagic { .. })
        ));
    }

    #[test]
    fn a_header_that_lies_about_its_length_is_rejected() {
        let h = pose_header(2);
        assert!(validate_pose(&h, &[PosePayload::default()]).is_err());
        let h = pose_header(7);
        assert!(validate_pose(&h, &[PosePayload::default(); 7]).is_err());
    }

    #[test]
    fn a_non_unit_orientation_is_rejected_only_where_marked_valid() {
        let mut b = PosePayload::default();
        b.orientations[3] = [0.0, 0.0, 0.0, 0.0];
        assert!(validate_pose(&pose_header(1), &[b]).is_ok());
        b.orientation_valid[3] = 1;
        assert!(validate_pose(&pose_header(1), &[b]).is_err());
    }

    #[test]
    fn garment_frames_are_checked_against_the_topology() {
        let tris = [[0u32, 1, 2], [0, 2, 3]];
        let id = topology_id(4, &tris);
        let data = vec![0.5f32; garment_slice_len(4, 2)];
        let h = FrameHeader {
            element_count: data.len() as u32,
            vertex_count: 4,
            triangle_count: 2,
            topology_id: id,
            ..FrameHeader::default()
        };
        assert_eq!(validate_garment(&h, &data, 4, 2, id), Ok(()));
        let v = GarmentView::split(&data, 4, 2).unwrap();
        assert_eq!((v.positions.len(), v.strain.len()), (4, 2));
        assert!(validate_garment(&h, &data, 5, 2, id).is_err());
        assert!(validate_garment(&h, &data, 4, 2, id ^ 1).is_err());
        let mut bad = data.clone();
        bad[13] = f32::INFINITY;
        let e = validate_garment(&h, &bad, 4, 2, id).unwrap_err();
        assert!(e.to_string().contains("strain[1]"), "{e}");
    }

    #[test]
    fn a_topology_with_an_index_past_the_vertices_is_rejected() {
        let tris = [[0u32, 1, 2], [0, 2, 9]];
        let data = topology_slice(&AvatarDescriptor::default(), &tris);
        let h = FrameHeader {
            element_count: data.len() as u32,
            vertex_count: 4,
            triangle_count: 2,
            topology_id: topology_id(4, &tris),
            ..FrameHeader::default()
        };
        let e = validate_topology(&h, &data).unwrap_err();
        assert!(e.to_string().contains("indices[5]"), "{e}");
    }

    #[test]
    fn a_topology_carries_the_avatar_and_refuses_one_no_renderer_can_build() {
        let tris = [[0u32, 1, 2], [0, 2, 3]];
        let m = crate::measurements::Measurements::preset(crate::measurements::Preset::Strong);
        let a = AvatarDescriptor::new(&m, 4000, crate::measurements::RestPose::T, [-0.05, 0.08]);
        let mut data = topology_slice(&a, &tris);
        let h = FrameHeader {
            element_count: data.len() as u32,
            vertex_count: 4,
            triangle_count: 2,
            topology_id: topology_id(4, &tris),
            ..FrameHeader::default()
        };
        let (got, t) = validate_topology(&h, &data).unwrap();
        assert_eq!(got, a);
        assert_eq!(got.measurements(), m);
        assert_eq!(got.rest_pose(), crate::measurements::RestPose::T);
        assert_eq!(t, &tris);
        data[0] = f32::NAN.to_bits(); // height
        let e = validate_topology(&h, &data).unwrap_err();
        assert!(e.to_string().contains("avatar.measurements[0]"), "{e}");
        let mut data = topology_slice(&a, &tris);
        data[AVATAR_WORDS - 1] = (-0.1f32).to_bits(); // upper strain limit
        let e = validate_topology(&h, &data).unwrap_err();
        assert!(e.to_string().contains("avatar.strain_limit"), "{e}");
    }
}
