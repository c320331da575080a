//! MakeHuman `.mhclo` garments: every garment vertex is bound to three vertices of the
//! MakeHuman base mesh (`base.obj`, hm08) with barycentric weights and an offset, which
//! gives a worn, collision-free state on that body. Units: MakeHuman decimetres → metres
//! (× 0.1), Y up (unchanged). The rest state is the garment's own 3D shape (its OBJ has
//! texture UVs, not pattern coordinates).

use super::obj::{read_obj, ObjData};
use super::{Garment, GarmentError, Result};
use glam::Vec3;
use std::path::Path;

/// One binding: three base-mesh vertices, weights, offset (decimetres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Binding {
    pub verts: [u32; 3],
    pub weights: [f32; 3],
    pub offset: Vec3,
}

/// Reads the bindings of a `.mhclo` file and the name of its OBJ.
pub fn read_mhclo(path: &Path) -> Result<(Vec<Binding>, String)> {
    let text = std::fs::read_to_string(path).map_err(|source| GarmentError::Io {
        path: path.into(),
        source,
    })?;
    let mut obj = None;
    let mut in_verts = false;
    let mut out = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let parse_err = |what: String| GarmentError::Parse {
            path: path.into(),
            line: ln + 1,
            what,
        };
        let w: Vec<&str> = line.split_whitespace().collect();
        if let Some(rest) = line.strip_prefix("obj_file ") {
            obj = Some(rest.trim().to_string());
            continue;
        }
        if w[0] == "verts" {
            in_verts = true;
            continue;
        }
        if !in_verts {
            continue;
        }
        let nums: std::result::Result<Vec<f64>, _> = w.iter().map(|s| s.parse::<f64>()).collect();
        let Ok(nums) = nums else {
            // A new section (e.g. `delete_verts`) ends the binding list.
            in_verts = false;
            continue;
        };
        let b = match nums.len() {
            1 => Binding {
                verts: [nums[0] as u32; 3],
                weights: [1.0, 0.0, 0.0],
                offset: Vec3::ZERO,
            },
            9 => Binding {
                verts: [nums[0] as u32, nums[1] as u32, nums[2] as u32],
                weights: [nums[3] as f32, nums[4] as f32, nums[5] as f32],
                offset: Vec3::new(nums[6] as f32, nums[7] as f32, nums[8] as f32),
            },
            n => {
                return Err(parse_err(format!(
                    "a binding needs 1 or 9 numbers, found {n}"
                )))
            }
        };
        if !b
            .weights
            .iter()
            .chain(b.offset.as_ref())
            .all(|v| v.is_finite())
        {
            return Err(parse_err("non-finite weight or offset".into()));
        }
        out.push(b);
    }
    let obj = obj.ok_or_else(|| GarmentError::Invalid {
        path: path.into(),
        what: "no `obj_file` line".into(),
    })?;
    Ok((out, obj))
}

/// Loads a MakeHuman garment bound to `base` (the MakeHuman base mesh, decimetres).
pub fn load(path: &Path, base_positions_dm: &[Vec3]) -> Result<Garment> {
    let (bind, obj_name) = read_mhclo(path)?;
    let obj_path = path.with_file_name(&obj_name);
    let ObjData {
        faces, positions, ..
    } = read_obj(&obj_path)?;
    if bind.len() != positions.len() {
        return Err(GarmentError::Invalid {
            path: path.into(),
            what: format!(
                "{} bindings for {} vertices in {}",
                bind.len(),
                positions.len(),
                obj_path.display()
            ),
        });
    }
    let mut p = Vec::with_capacity(bind.len());
    for (i, b) in bind.iter().enumerate() {
        let mut q = b.offset;
        for k in 0..3 {
            let v = base_positions_dm.get(b.verts[k] as usize).ok_or_else(|| {
                GarmentError::Invalid {
                    path: path.into(),
                    what: format!(
                        "binding of vertex {i} names base vertex {} of {}",
                        b.verts[k],
                        base_positions_dm.len()
                    ),
                }
            })?;
            q += *v * b.weights[k];
        }
        p.push(q * crate::geometry::MAKEHUMAN_TO_METRES);
    }
    let tris: Vec<[u32; 3]> = faces.iter().map(|f| f.map(|c| c.0)).collect();
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut g = Garment::from_rest_shape(&name, p, tris);
    g.drop_degenerate();
    g.validate()?;
    Ok(g)
}
