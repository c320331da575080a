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
    /// The standard body at the sim's default resolution, A pose, ±10%.
    fn default() -> Self {
        use crate::measurements::{Measurements, Preset, RestPose};
        AvatarDescriptor::new(
            &Measurements::preset(Preset::Standard),
            crate::avatar::body::DEFAULT_VERTICES,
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

mod validate;
pub use validate::*;
