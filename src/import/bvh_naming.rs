//! The joint namings of BVH exporters ([`NAMINGS`]): for each, per Kinect joint, the BVH
//! joint names that stand for it. The importer ([`super::bvh`]) tries them in order.

use crate::skeleton::{Joint, JOINT_COUNT};

/// A joint naming that BVH exporters use: per Kinect joint, candidate BVH joint names
/// (compared without case, after a `prefix:` such as Mixamo's `mixamorig:` and Rigify's
/// `DEF-`) and whether to take the joint's end site where it has one.
pub struct Naming {
    pub name: &'static str,
    pub joints: [(Joint, &'static [&'static str], bool); JOINT_COUNT],
}

/// One naming's table from its names in Kinect joint order (SpineBase, SpineMid, Neck,
/// Head, ShoulderLeft, ElbowLeft, WristLeft, HandLeft, the right arm, the left leg, the
/// right leg, SpineShoulder, HandTipLeft, ThumbLeft, HandTipRight, ThumbRight).
const fn naming(name: &'static str, names: [&'static [&'static str]; JOINT_COUNT]) -> Naming {
    let mut joints = [(Joint::SpineBase, names[0], false); JOINT_COUNT];
    let mut k = 0;
    while k < JOINT_COUNT {
        let j = Joint::ALL[k];
        let end = matches!(
            j,
            Joint::Head
                | Joint::HandTipLeft
                | Joint::ThumbLeft
                | Joint::HandTipRight
                | Joint::ThumbRight
        );
        joints[k] = (j, names[k], end);
        k += 1;
    }
    Naming { name, joints }
}

/// The namings tried, in this order; the first that names all 25 Kinect joints is used.
pub const NAMINGS: [Naming; 5] = [
    // CMU as converted for 3ds Max (cgspeed's "Daz/3dsMax-friendly" files).
    naming(
        "CMU/3ds Max",
        [
            &["Hips"],
            &["Chest"],
            &["Neck"],
            &["Head"],
            &["LeftShoulder"],
            &["LeftElbow"],
            &["LeftWrist"],
            &["lhand"],
            &["RightShoulder"],
            &["RightElbow"],
            &["RightWrist"],
            &["rhand"],
            &["LeftHip"],
            &["LeftKnee"],
            &["LeftAnkle"],
            &["LeftToe"],
            &["RightHip"],
            &["RightKnee"],
            &["RightAnkle"],
            &["RightToe"],
            &["lowerneck"],
            &["LFingers"],
            &["LThumb"],
            &["RFingers"],
            &["RThumb"],
        ],
    ),
    // CMU's ASF skeleton with MotionBuilder names (cgspeed's MotionBuilder-friendly files):
    // LowerBack, Spine, Spine1 for the back, Neck, Neck1 for the neck, LeftFingerBase.
    naming(
        "MotionBuilder/ASF",
        [
            &["Hips"],
            &["Spine"],
            &["Neck1"],
            &["Head"],
            &["LeftArm"],
            &["LeftForeArm"],
            &["LeftHand"],
            &["LeftFingerBase"],
            &["RightArm"],
            &["RightForeArm"],
            &["RightHand"],
            &["RightFingerBase"],
            &["LeftUpLeg"],
            &["LeftLeg"],
            &["LeftFoot"],
            &["LeftToeBase"],
            &["RightUpLeg"],
            &["RightLeg"],
            &["RightFoot"],
            &["RightToeBase"],
            &["Neck"],
            &["LeftHandIndex1", "LFingers"],
            &["LThumb", "LeftHandThumb1"],
            &["RightHandIndex1", "RFingers"],
            &["RThumb", "RightHandThumb1"],
        ],
    ),
    // Mixamo (`mixamorig:` prefix, stripped): Spine, Spine1, Spine2 up the back.
    naming(
        "Mixamo",
        [
            &["Hips"],
            &["Spine1"],
            &["Neck"],
            &["Head"],
            &["LeftArm"],
            &["LeftForeArm"],
            &["LeftHand"],
            &["LeftHandMiddle1", "LeftHandIndex1"],
            &["RightArm"],
            &["RightForeArm"],
            &["RightHand"],
            &["RightHandMiddle1", "RightHandIndex1"],
            &["LeftUpLeg"],
            &["LeftLeg"],
            &["LeftFoot"],
            &["LeftToeBase"],
            &["RightUpLeg"],
            &["RightLeg"],
            &["RightFoot"],
            &["RightToeBase"],
            &["Spine2"],
            &[
                "LeftHandMiddle3",
                "LeftHandIndex3",
                "LeftHandMiddle2",
                "LeftHandIndex2",
            ],
            &["LeftHandThumb2", "LeftHandThumb1"],
            &[
                "RightHandMiddle3",
                "RightHandIndex3",
                "RightHandMiddle2",
                "RightHandIndex2",
            ],
            &["RightHandThumb2", "RightHandThumb1"],
        ],
    ),
    // Blender's Rigify (deform bones `DEF-…`, prefix stripped, or the metarig's names).
    naming(
        "Blender/Rigify",
        [
            &["spine"],
            &["spine.002", "spine.001"],
            &["spine.004", "neck"],
            &["spine.006", "head", "spine.005"],
            &["upper_arm.L"],
            &["forearm.L"],
            &["hand.L"],
            &["f_middle.01.L", "f_index.01.L"],
            &["upper_arm.R"],
            &["forearm.R"],
            &["hand.R"],
            &["f_middle.01.R", "f_index.01.R"],
            &["thigh.L"],
            &["shin.L"],
            &["foot.L"],
            &["toe.L"],
            &["thigh.R"],
            &["shin.R"],
            &["foot.R"],
            &["toe.R"],
            &["spine.003"],
            &["f_middle.03.L", "f_index.03.L"],
            &["thumb.03.L", "thumb.02.L"],
            &["f_middle.03.R", "f_index.03.R"],
            &["thumb.03.R", "thumb.02.R"],
        ],
    ),
    // MakeHuman / MPFB's default skeleton.
    naming(
        "MakeHuman",
        [
            &["root"],
            &["spine03"],
            &["neck01"],
            &["head"],
            &["upperarm01.L"],
            &["lowerarm01.L"],
            &["wrist.L"],
            &["finger3-1.L"],
            &["upperarm01.R"],
            &["lowerarm01.R"],
            &["wrist.R"],
            &["finger3-1.R"],
            &["upperleg01.L"],
            &["lowerleg01.L"],
            &["foot.L"],
            &["toe3-1.L"],
            &["upperleg01.R"],
            &["lowerleg01.R"],
            &["foot.R"],
            &["toe3-1.R"],
            &["spine01"],
            &["finger3-3.L"],
            &["finger1-3.L"],
            &["finger3-3.R"],
            &["finger1-3.R"],
        ],
    ),
];

/// A BVH joint's name without an exporter's prefix (`mixamorig:`, `Armature|`, `DEF-`).
pub(super) fn bare(name: &str) -> &str {
    let n = name.rsplit([':', '|']).next().unwrap_or(name);
    n.strip_prefix("DEF-").unwrap_or(n)
}
