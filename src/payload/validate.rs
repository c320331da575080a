//! The checks a receiver runs before trusting a message: header, counts, finiteness,
//! ranges and unit quaternions, each error naming the topic, the frame and the field.

use super::*;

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
