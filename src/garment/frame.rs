//! How a garment file's coordinates map onto tryon's: metres, Y up, the wearer's front
//! facing +Z and their left at +X (right-handed).
//!
//! A [`FileFrame`] names the file's up axis, the axis its front faces, and its unit. The
//! conventions of the files tryon reads are known ([`FileFrame::BERKELEY`]: Z up, front
//! −Y, metres; MakeHuman and tryon's own files: Y up, front +Z); a scene can state them
//! (`[garment] up`, `facing`, `units`), and the unit of a plain OBJ is detected from its
//! size ([`detect_units`]: a MakeHuman garment OBJ is in decimetres, ~10× a body in
//! metres).

use super::Garment;
use glam::{Mat3, Vec3};

/// A signed coordinate axis of a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    PosX,
    NegX,
    PosY,
    NegY,
    PosZ,
    NegZ,
}

impl Axis {
    /// `x`, `+x`, `-x`, `y`, ... (case-insensitive).
    pub fn parse(s: &str) -> Option<Axis> {
        Some(match s.trim().to_ascii_lowercase().as_str() {
            "x" | "+x" => Axis::PosX,
            "-x" => Axis::NegX,
            "y" | "+y" => Axis::PosY,
            "-y" => Axis::NegY,
            "z" | "+z" => Axis::PosZ,
            "-z" => Axis::NegZ,
            _ => return None,
        })
    }

    pub fn vec(self) -> Vec3 {
        match self {
            Axis::PosX => Vec3::X,
            Axis::NegX => Vec3::NEG_X,
            Axis::PosY => Vec3::Y,
            Axis::NegY => Vec3::NEG_Y,
            Axis::PosZ => Vec3::Z,
            Axis::NegZ => Vec3::NEG_Z,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Axis::PosX => "+x",
            Axis::NegX => "-x",
            Axis::PosY => "+y",
            Axis::NegY => "-y",
            Axis::PosZ => "+z",
            Axis::NegZ => "-z",
        }
    }
}

/// A file's up axis, front axis and unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FileFrame {
    pub up: Axis,
    /// The direction the wearer's front faces.
    pub front: Axis,
    pub metres_per_unit: f32,
}

impl FileFrame {
    /// tryon's own frame (and MakeHuman's, after its decimetres): Y up, front +Z, metres.
    pub const TRYON: FileFrame = FileFrame {
        up: Axis::PosY,
        front: Axis::PosZ,
        metres_per_unit: 1.0,
    };

    /// The UC Berkeley Garment Library (ArcSim): Z up, the front facing −Y (the T-shirt's
    /// neckline dips on that side), metres.
    pub const BERKELEY: FileFrame = FileFrame {
        up: Axis::PosZ,
        front: Axis::NegY,
        metres_per_unit: 1.0,
    };

    /// The rotation that takes the file's axes onto tryon's (None when `up` and `front`
    /// are not perpendicular).
    pub fn rotation(&self) -> Option<Mat3> {
        let (u, f) = (self.up.vec(), self.front.vec());
        if u.dot(f).abs() > 1e-6 {
            return None;
        }
        // Rows: the file's right (its +X in tryon), up and front.
        Some(Mat3::from_cols(u.cross(f), u, f).transpose())
    }

    /// Moves `g` from this frame into tryon's: positions and the built shape rotated and
    /// scaled, material coordinates scaled (a pattern keeps its shape, in metres).
    /// Refused (false, `g` unchanged) when the axes are not perpendicular.
    pub fn apply(&self, g: &mut Garment) -> bool {
        let Some(r) = self.rotation() else {
            return false;
        };
        let s = self.metres_per_unit;
        if r == Mat3::IDENTITY && s == 1.0 {
            return true;
        }
        for p in g.positions.iter_mut().chain(g.built.iter_mut()) {
            *p = r * *p * s;
        }
        for uv in g.tri_uv.iter_mut().flatten() {
            *uv *= s;
        }
        true
    }
}

/// Units by name: `m`, `dm`, `cm`, `mm` → metres per unit.
pub fn parse_units(s: &str) -> Option<f32> {
    Some(match s.trim().to_ascii_lowercase().as_str() {
        "m" | "metres" | "meters" => 1.0,
        "dm" | "decimetres" | "decimeters" => 0.1,
        "cm" | "centimetres" | "centimeters" => 0.01,
        "mm" | "millimetres" | "millimeters" => 0.001,
        _ => return None,
    })
}

/// The unit of a garment file from its size: a garment is at most about 3 m across in
/// metres (a long-sleeved shirt in a T pose is 1.7 m), so 3-30 units across is decimetres
/// (MakeHuman: a suit 14.5 dm tall), 30-300 centimetres, more millimetres.
pub fn detect_units(positions: &[Vec3]) -> f32 {
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for p in positions {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let extent = (hi - lo).max_element();
    if !extent.is_finite() || extent <= 3.0 {
        1.0
    } else if extent <= 30.0 {
        0.1
    } else if extent <= 300.0 {
        0.01
    } else {
        0.001
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_berkeley_frame_turns_z_up_and_front_minus_y_into_y_up_and_front_plus_z() {
        let r = FileFrame::BERKELEY.rotation().unwrap();
        assert!((r * Vec3::Z).abs_diff_eq(Vec3::Y, 1e-6));
        assert!((r * Vec3::NEG_Y).abs_diff_eq(Vec3::Z, 1e-6));
        assert!((r * Vec3::X).abs_diff_eq(Vec3::X, 1e-6));
        assert!((r.determinant() - 1.0).abs() < 1e-6);
        assert_eq!(FileFrame::TRYON.rotation().unwrap(), Mat3::IDENTITY);
        let bad = FileFrame {
            up: Axis::PosZ,
            front: Axis::NegZ,
            metres_per_unit: 1.0,
        };
        assert!(bad.rotation().is_none());
    }

    #[test]
    fn a_garment_fourteen_units_tall_is_in_decimetres_and_one_and_a_half_in_metres() {
        let tall = [Vec3::ZERO, Vec3::Y * 14.5];
        assert_eq!(detect_units(&tall), 0.1);
        assert_eq!(detect_units(&[Vec3::ZERO, Vec3::Y * 1.5]), 1.0);
        assert_eq!(detect_units(&[Vec3::ZERO, Vec3::Y * 145.0]), 0.01);
        assert_eq!(parse_units("dm"), Some(0.1));
        assert_eq!(parse_units("feet"), None);
    }
}
