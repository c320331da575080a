//! The stream's skeleton: Kinect v2's 25 joints, in the SDK's standard order and names.
//!
//! Every pose stream in tryon (Kinect CSV, KERAAL, BVH, synthetic, live UDP) is mapped onto
//! this skeleton. Rigs of avatars may differ; they map onto it by an explicit table
//! (see `avatar::rig`).

use serde::{Deserialize, Serialize};

/// Number of joints of the Kinect v2 skeleton.
pub const JOINT_COUNT: usize = 25;

/// A Kinect v2 joint. The discriminant is the joint's index in the SDK's order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[repr(u8)]
pub enum Joint {
    SpineBase = 0,
    SpineMid = 1,
    Neck = 2,
    Head = 3,
    ShoulderLeft = 4,
    ElbowLeft = 5,
    WristLeft = 6,
    HandLeft = 7,
    ShoulderRight = 8,
    ElbowRight = 9,
    WristRight = 10,
    HandRight = 11,
    HipLeft = 12,
    KneeLeft = 13,
    AnkleLeft = 14,
    FootLeft = 15,
    HipRight = 16,
    KneeRight = 17,
    AnkleRight = 18,
    FootRight = 19,
    SpineShoulder = 20,
    HandTipLeft = 21,
    ThumbLeft = 22,
    HandTipRight = 23,
    ThumbRight = 24,
}

/// Coarse body regions, used to build only the colliders a garment can touch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BodyPart {
    Torso,
    Head,
    LeftArm,
    RightArm,
    LeftLeg,
    RightLeg,
}

impl BodyPart {
    /// Every part: the whole body.
    pub const ALL: [BodyPart; 6] = [
        BodyPart::Torso,
        BodyPart::Head,
        BodyPart::LeftArm,
        BodyPart::RightArm,
        BodyPart::LeftLeg,
        BodyPart::RightLeg,
    ];
}

impl Joint {
    /// All joints in index order.
    pub const ALL: [Joint; JOINT_COUNT] = [
        Joint::SpineBase,
        Joint::SpineMid,
        Joint::Neck,
        Joint::Head,
        Joint::ShoulderLeft,
        Joint::ElbowLeft,
        Joint::WristLeft,
        Joint::HandLeft,
        Joint::ShoulderRight,
        Joint::ElbowRight,
        Joint::WristRight,
        Joint::HandRight,
        Joint::HipLeft,
        Joint::KneeLeft,
        Joint::AnkleLeft,
        Joint::FootLeft,
        Joint::HipRight,
        Joint::KneeRight,
        Joint::AnkleRight,
        Joint::FootRight,
        Joint::SpineShoulder,
        Joint::HandTipLeft,
        Joint::ThumbLeft,
        Joint::HandTipRight,
        Joint::ThumbRight,
    ];

    /// Index in the Kinect v2 order.
    pub fn index(self) -> usize {
        self as usize
    }

    /// Joint of a Kinect v2 index, `None` past 24.
    pub fn from_index(i: usize) -> Option<Joint> {
        Joint::ALL.get(i).copied()
    }

    /// The SDK's name (`JointType_SpineBase` without the prefix).
    pub fn name(self) -> &'static str {
        JOINT_NAMES[self.index()]
    }

    /// Joint of an SDK name (case-sensitive, as in [`Joint::name`]).
    pub fn from_name(name: &str) -> Option<Joint> {
        JOINT_NAMES
            .iter()
            .position(|n| *n == name)
            .and_then(Joint::from_index)
    }

    /// Parent in the Kinect v2 hierarchy (rooted at SpineBase), `None` for the root.
    pub fn parent(self) -> Option<Joint> {
        use Joint::*;
        Some(match self {
            SpineBase => return None,
            SpineMid => SpineBase,
            SpineShoulder => SpineMid,
            Neck => SpineShoulder,
            Head => Neck,
            ShoulderLeft => SpineShoulder,
            ElbowLeft => ShoulderLeft,
            WristLeft => ElbowLeft,
            HandLeft => WristLeft,
            HandTipLeft => HandLeft,
            ThumbLeft => WristLeft,
            ShoulderRight => SpineShoulder,
            ElbowRight => ShoulderRight,
            WristRight => ElbowRight,
            HandRight => WristRight,
            HandTipRight => HandRight,
            ThumbRight => WristRight,
            HipLeft => SpineBase,
            KneeLeft => HipLeft,
            AnkleLeft => KneeLeft,
            FootLeft => AnkleLeft,
            HipRight => SpineBase,
            KneeRight => HipRight,
            AnkleRight => KneeRight,
            FootRight => AnkleRight,
        })
    }

    /// Children in the hierarchy.
    pub fn children(self) -> impl Iterator<Item = Joint> {
        Joint::ALL
            .into_iter()
            .filter(move |j| j.parent() == Some(self))
    }

    /// Leaf joints, whose Kinect orientation is undefined (all-zero in the files).
    pub fn is_leaf(self) -> bool {
        self.children().next().is_none()
    }

    /// The body region the bone ending at this joint belongs to.
    pub fn body_part(self) -> BodyPart {
        use Joint::*;
        match self {
            SpineBase | SpineMid | SpineShoulder => BodyPart::Torso,
            Neck | Head => BodyPart::Head,
            ShoulderLeft | ElbowLeft | WristLeft | HandLeft | HandTipLeft | ThumbLeft => {
                BodyPart::LeftArm
            }
            ShoulderRight | ElbowRight | WristRight | HandRight | HandTipRight | ThumbRight => {
                BodyPart::RightArm
            }
            HipLeft | KneeLeft | AnkleLeft | FootLeft => BodyPart::LeftLeg,
            HipRight | KneeRight | AnkleRight | FootRight => BodyPart::RightLeg,
        }
    }
}

/// SDK names in index order.
pub const JOINT_NAMES: [&str; JOINT_COUNT] = [
    "SpineBase",
    "SpineMid",
    "Neck",
    "Head",
    "ShoulderLeft",
    "ElbowLeft",
    "WristLeft",
    "HandLeft",
    "ShoulderRight",
    "ElbowRight",
    "WristRight",
    "HandRight",
    "HipLeft",
    "KneeLeft",
    "AnkleLeft",
    "FootLeft",
    "HipRight",
    "KneeRight",
    "AnkleRight",
    "FootRight",
    "SpineShoulder",
    "HandTipLeft",
    "ThumbLeft",
    "HandTipRight",
    "ThumbRight",
];

/// Joints ordered so that every parent comes before its children (for forward passes).
pub fn topological_order() -> [Joint; JOINT_COUNT] {
    let mut out = [Joint::SpineBase; JOINT_COUNT];
    let mut n = 0;
    let mut stack = vec![Joint::SpineBase];
    while let Some(j) = stack.pop() {
        out[n] = j;
        n += 1;
        let mut ch: Vec<Joint> = j.children().collect();
        ch.reverse();
        stack.extend(ch);
    }
    debug_assert_eq!(n, JOINT_COUNT);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_joint_but_the_root_has_a_parent_and_names_round_trip() {
        for j in Joint::ALL {
            assert_eq!(Joint::from_name(j.name()), Some(j));
            assert_eq!(Joint::from_index(j.index()), Some(j));
            assert_eq!(j.parent().is_none(), j == Joint::SpineBase);
        }
    }

    #[test]
    fn topological_order_puts_parents_first() {
        let order = topological_order();
        let pos = |j: Joint| order.iter().position(|x| *x == j).unwrap();
        for j in Joint::ALL {
            if let Some(p) = j.parent() {
                assert!(pos(p) < pos(j), "{:?} before {:?}", p, j);
            }
        }
    }

    #[test]
    fn leaf_joints_are_the_ones_kinect_leaves_without_orientation() {
        use Joint::*;
        let leaves: Vec<Joint> = Joint::ALL.into_iter().filter(|j| j.is_leaf()).collect();
        assert_eq!(
            leaves,
            vec![
                Head,
                FootLeft,
                FootRight,
                HandTipLeft,
                ThumbLeft,
                HandTipRight,
                ThumbRight
            ]
        );
    }
}
