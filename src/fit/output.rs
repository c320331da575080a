//! Fit outputs: the fitted garment as OBJ keeping its material coordinates (`vt` per
//! corner = the pattern's (u, v) in metres, `g` per panel), the stress-map PNG, the report.

use super::{FitError, FitOutcome, Result};
use crate::render::{GarmentData, GarmentShading, MeshData, RenderFrame};
use std::fmt::Write as _;
use std::path::Path;

/// Writes `g` as OBJ: `v` world positions (metres, Y up), `#b` its built shape where it
/// has been moved from it, `vt` per vertex and panel ([`Garment::obj_uv`]: the pattern's
/// (u, v) in metres, a MakeHuman garment's texture coordinates), faces `v/vt`, one group
/// per panel. A vertex gets one `vt` per distinct coordinate it has, so it is split only
/// where the pattern is cut (the seams) and other tools load one piece per panel. `#r`
/// lines hold the rest shape of the triangles whose rest is not their `vt` (eased yokes
/// and sleeve caps, MakeHuman garments), so [`crate::garment::obj::load_tryon`] reads back
/// the garment exactly.
///
/// [`Garment::obj_uv`]: crate::garment::Garment::obj_uv
pub fn write_obj(g: &crate::garment::Garment, path: &Path) -> Result<()> {
    let (vt, corners) = vertex_uvs(g);
    let mut s = String::with_capacity(g.positions.len() * 40 + g.triangles.len() * 60);
    let _ = writeln!(
        s,
        "{} `{}`: v = world (m, Y up), #b = built shape (m), vt = material (pattern) coordinates (m), #r = rest shape where not vt",
        crate::garment::obj::TRYON_OBJ_HEADER,
        g.name
    );
    for p in &g.positions {
        let _ = writeln!(s, "v {:.6} {:.6} {:.6}", p.x, p.y, p.z);
    }
    // The built shape (bending rest) of a garment that has been moved, if any: a comment
    // line per vertex that other readers skip and `load_tryon` reads back.
    for p in &g.built {
        let _ = writeln!(s, "#b {:.6} {:.6} {:.6}", p.x, p.y, p.z);
    }
    for c in &vt {
        let _ = writeln!(s, "vt {:.6} {:.6}", c.x, c.y);
    }
    let uv = g.obj_uv();
    for (t, rest) in g.tri_uv.iter().enumerate() {
        if rest.iter().zip(&uv[t]).any(|(a, b)| a.distance(*b) > 1e-6) {
            let _ = write!(s, "#r {}", t + 1);
            for c in rest {
                let _ = write!(s, " {:.6} {:.6}", c.x, c.y);
            }
            s.push('\n');
        }
    }
    let mut panel = u16::MAX;
    for (t, tri) in g.triangles.iter().enumerate() {
        let p = g.tri_panel.get(t).copied().unwrap_or(0);
        if p != panel {
            panel = p;
            let name = g
                .panels
                .get(p as usize)
                .map(String::as_str)
                .unwrap_or("panel");
            let _ = writeln!(s, "g {name}");
        }
        let k = corners[t];
        let _ = writeln!(
            s,
            "f {}/{} {}/{} {}/{}",
            tri[0] + 1,
            k[0] + 1,
            tri[1] + 1,
            k[1] + 1,
            tri[2] + 1,
            k[2] + 1
        );
    }
    std::fs::write(path, s).map_err(|e| FitError::Output {
        path: path.display().to_string(),
        what: e.to_string(),
    })
}

/// One texture coordinate per distinct (vertex, panel, coordinate) of `g`'s corners, and
/// each triangle's three indices into them. Coordinates equal to 1 µm are one.
fn vertex_uvs(g: &crate::garment::Garment) -> (Vec<glam::Vec2>, Vec<[u32; 3]>) {
    let uv = g.obj_uv();
    let mut index: std::collections::HashMap<(u32, u16, i64, i64), u32> = Default::default();
    let mut vt = Vec::new();
    let corners = g
        .triangles
        .iter()
        .enumerate()
        .map(|(t, tri)| {
            let p = g.tri_panel.get(t).copied().unwrap_or(0);
            std::array::from_fn(|c| {
                let u = uv[t][c];
                let key = (
                    tri[c],
                    p,
                    (u.x as f64 * 1e6).round() as i64,
                    (u.y as f64 * 1e6).round() as i64,
                );
                *index.entry(key).or_insert_with(|| {
                    vt.push(u);
                    vt.len() as u32 - 1
                })
            })
        })
        .collect();
    (vt, corners)
}

/// Renders the stress map of a fit (headless) to `path`; `acknowledgment` is stamped
/// at the bottom (the Berkeley line for Berkeley garments).
pub fn write_stress_png(
    outcome: &FitOutcome,
    path: &Path,
    acknowledgment: Option<String>,
) -> Result<()> {
    let limit = outcome.report.strain_limit[1].max(-outcome.report.strain_limit[0]);
    let frame = RenderFrame {
        body: Some(MeshData {
            positions: outcome.body.positions.clone(),
            normals: outcome.body_normals.clone(),
            triangles: outcome.body.triangles.clone(),
        }),
        garment: Some(GarmentData {
            positions: outcome.garment.positions.clone(),
            triangles: outcome.garment.triangles.clone(),
            shading: GarmentShading::Strain {
                eta: outcome.eta.clone(),
                limit: if limit > 0.0 { limit } else { 0.1 },
            },
        }),
        overlay: format!(
            "{} on {}: {:.1}% within limits, stretched {:+.2}%",
            outcome.report.garment,
            outcome.report.target,
            100.0 * outcome.report.within_limits_fraction,
            100.0 * outcome.report.world_area_change
        ),
        acknowledgment,
        ..Default::default()
    };
    Ok(crate::render::write_frame_png(&frame, 800, path)?)
}

/// Writes `DIR/<stem>.obj`, `DIR/<stem>-stress.png` (a failure to render is reported on
/// stderr, not fatal: the fit itself is done) and `DIR/<stem>.json`.
/// The stress pictures `write_all` wrote for `stems` in `dir`, as one contact sheet
/// (`contact-sheet.png`, thumbnails in the order given, each labelled with its stem): the
/// paper's Fig. 8 for the `table2` case, the runs with and without twist side by side for
/// `fig4-twist` and `fig12-retarget`.
pub fn write_contact_sheet(dir: &Path, stems: &[&str]) -> Result<std::path::PathBuf> {
    let err = |what: String| FitError::Output {
        path: dir.display().to_string(),
        what,
    };
    let images = stems
        .iter()
        .map(|s| crate::render::read_png(&dir.join(format!("{s}-stress.png"))))
        .collect::<std::result::Result<Vec<_>, _>>()
        .map_err(|e| err(e.to_string()))?;
    let labels: Vec<String> = stems.iter().map(|s| s.to_string()).collect();
    let sheet =
        crate::render::contact_sheet_labelled(&images, &labels).map_err(|e| err(e.to_string()))?;
    let path = dir.join("contact-sheet.png");
    crate::render::write_png(&path, &sheet).map_err(|e| err(e.to_string()))?;
    Ok(path)
}

pub fn write_all(outcome: &FitOutcome, dir: &Path, stem: &str) -> Result<Vec<String>> {
    std::fs::create_dir_all(dir).map_err(|e| FitError::Output {
        path: dir.display().to_string(),
        what: e.to_string(),
    })?;
    let mut files = Vec::new();
    let obj = dir.join(format!("{stem}.obj"));
    write_obj(&outcome.garment, &obj)?;
    files.push(obj.display().to_string());
    let png = dir.join(format!("{stem}-stress.png"));
    match write_stress_png(outcome, &png, None) {
        Ok(()) => files.push(png.display().to_string()),
        Err(e) => eprintln!("fit: stress map not written: {e}"),
    }
    let json = dir.join(format!("{stem}.json"));
    let text = serde_json::to_string_pretty(&outcome.report).expect("the report serializes");
    std::fs::write(&json, text).map_err(|e| FitError::Output {
        path: json.display().to_string(),
        what: e.to_string(),
    })?;
    files.push(json.display().to_string());
    Ok(files)
}
