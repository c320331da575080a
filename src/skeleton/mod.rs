//! The stream skeleton (Kinect v2 topology) and retargeting onto an avatar (paper §4.2-4.3).

pub mod joints;

pub use joints::{BodyPart, Joint, JOINT_COUNT, JOINT_NAMES};
pub mod retarget;
pub mod swing_twist;
