//! Off-screen rendering on whatever adapter is here (Mesa's llvmpipe/lavapipe on a machine
//! without a GPU). Without any adapter the tests print why and return.

mod gate;

use glam::{Vec2, Vec3};
use tryon::measurements::{Measurements, Preset};
use tryon::render::{
    self, check_picture, compare, preview, srgb_to_linear, GarmentData, GarmentShading, Image,
    RenderError, RenderFrame, Renderer,
};
use tryon::stress_map::{self, stress_color};

fn renderer(w: u32, h: u32) -> Option<Renderer> {
    match Renderer::new_headless(w, h) {
        Ok(r) => {
            eprintln!("adapter: {}", r.adapter_name());
            Some(r)
        }
        Err(RenderError::NoAdapter(why)) => {
            gate::skip("TRYON_REQUIRE_GPU", &format!("no graphics adapter ({why})"))
        }
        Err(e) => panic!("renderer failed: {e}"),
    }
}

fn draw(r: &mut Renderer, f: &RenderFrame) -> Image {
    r.update(f);
    r.render()
        .unwrap()
        .expect("an off-screen renderer returns its image")
}

/// The fixed golden scene: the stand-in body and tube top at rest, skeleton overlay, text.
fn golden_scene() -> RenderFrame {
    let mut f = preview::frame(&Measurements::preset(Preset::Standard), 0);
    f.overlay = "GOLDEN 0123456789".into();
    f.acknowledgment = Some(render::BERKELEY_ACKNOWLEDGMENT.into());
    f
}

/// Tolerance against the reference: mean absolute difference per channel below 1.5 steps
/// (of 255) and at most 0.5 % of pixels off by more than 40 in some channel. Rasterisers
/// differ at edges (llvmpipe through GL vs lavapipe through Vulkan); a changed scene,
/// colour or camera moves far more.
const MEAN_ABS_MAX: f32 = 1.5;
const SHARE_OFF_MAX: f32 = 0.005;
const OFF_THRESHOLD: u8 = 40;

#[test]
fn the_golden_scene_matches_its_reference_image_within_tolerance() {
    let Some(mut r) = renderer(320, 240) else {
        return;
    };
    r.options.skeleton = true;
    let img = draw(&mut r, &golden_scene());
    let reference =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/preview_320x240.png");
    if std::env::var_os("TRYON_BLESS").is_some() {
        render::write_png(&reference, &img).unwrap();
        eprintln!("wrote the reference {}", reference.display());
    }
    let want = render::read_png(&reference).unwrap();
    let d = compare(&img, &want, OFF_THRESHOLD).unwrap();
    eprintln!("against the reference: {d:?}");
    if d.mean_abs > MEAN_ABS_MAX || d.share_off > SHARE_OFF_MAX {
        let got = std::env::temp_dir().join("tryon_golden_got.png");
        render::write_png(&got, &img).unwrap();
        panic!(
            "golden image differs: {d:?} (rendered image in {})",
            got.display()
        );
    }
    // The same comparison catches a real change: the fabric view instead of the stress map.
    r.options.stress_map = false;
    let fabric = draw(&mut r, &golden_scene());
    let d = compare(&fabric, &want, OFF_THRESHOLD).unwrap();
    assert!(
        d.share_off > SHARE_OFF_MAX,
        "the check did not notice the stress map was off: {d:?}"
    );
}

#[test]
fn strain_values_come_out_of_the_renderer_in_the_documented_colours() {
    let Some(mut r) = renderer(480, 120) else {
        return;
    };
    r.options.lighting = false;
    r.options.floor = false;
    r.camera.yaw = 0.0;
    r.camera.pitch = 0.0;
    let cases: [([f32; 2], [f32; 3]); 7] = [
        ([1.0, 1.0], stress_map::NEUTRAL),
        ([1.05, 1.0], stress_map::HALF_STRETCH),
        ([1.10, 1.0], stress_map::FULL_STRETCH),
        ([1.30, 1.0], stress_map::OVER_STRETCH),
        ([1.0, 0.95], stress_map::HALF_COMPRESSION),
        ([1.0, 0.90], stress_map::FULL_COMPRESSION),
        ([1.0, 0.70], stress_map::OVER_COMPRESSION),
    ];
    // One square per case in a row, facing the camera (+Z), two triangles each.
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    let mut eta = Vec::new();
    for (k, (e, _)) in cases.iter().enumerate() {
        let x = k as f32 * 1.2;
        let b = positions.len() as u32;
        positions.extend([
            Vec3::new(x, 0.0, 0.0),
            Vec3::new(x + 1.0, 0.0, 0.0),
            Vec3::new(x + 1.0, 1.0, 0.0),
            Vec3::new(x, 1.0, 0.0),
        ]);
        triangles.extend([[b, b + 1, b + 2], [b, b + 2, b + 3]]);
        eta.extend([*e, *e]);
    }
    let frame = RenderFrame {
        garment: Some(GarmentData {
            positions,
            triangles,
            shading: GarmentShading::Strain { eta, limit: 0.1 },
        }),
        ..Default::default()
    };
    let check = |img: &Image, vp: glam::Mat4, want: &dyn Fn(usize) -> [f32; 3]| {
        for (k, (eta, _)) in cases.iter().enumerate() {
            let c = vp.project_point3(Vec3::new(k as f32 * 1.2 + 0.5, 0.5, 0.0));
            let p = Vec2::new(
                (c.x + 1.0) * 0.5 * img.width as f32,
                (1.0 - c.y) * 0.5 * img.height as f32,
            );
            let px = img.pixel(p.x as u32, p.y as u32);
            let got: Vec<f32> = px[..3].iter().map(|&v| srgb_to_linear(v)).collect();
            let w = want(k);
            for ch in 0..3 {
                assert!(
                    (got[ch] - w[ch]).abs() < 0.02,
                    "case {k} ({eta:?}): pixel {px:?} = linear {got:?}, documented {w:?}"
                );
            }
        }
    };
    let img = draw(&mut r, &frame);
    let vp = r.last_view_proj().unwrap();
    check(&img, vp, &|k| cases[k].1);
    check(&img, vp, &|k| {
        stress_color(cases[k].0[0], cases[k].0[1], 0.1)
    });
    // Stress map off: every square is plain fabric.
    r.options.stress_map = false;
    let img = draw(&mut r, &frame);
    check(&img, r.last_view_proj().unwrap(), &|_| render::mesh::FABRIC);
}

#[test]
fn an_empty_frame_renders_blank_and_fails_the_picture_check() {
    let Some(mut r) = renderer(320, 240) else {
        return;
    };
    let empty = draw(&mut r, &RenderFrame::default());
    assert!(matches!(check_picture(&empty), Err(RenderError::Blank(_))));
    let scene = draw(
        &mut r,
        &preview::frame(&Measurements::preset(Preset::Standard), 0),
    );
    let stats = check_picture(&scene).unwrap();
    assert!(stats.foreground_share > 0.2, "{stats:?}");
}

#[test]
fn the_acknowledgment_line_is_stamped_at_the_bottom_only() {
    let Some(mut r) = renderer(320, 240) else {
        return;
    };
    let mut f = preview::frame(&Measurements::preset(Preset::Standard), 0);
    let plain = draw(&mut r, &f);
    f.acknowledgment = Some(render::BERKELEY_ACKNOWLEDGMENT.into());
    let stamped = draw(&mut r, &f);
    let rows_changed: Vec<u32> = (0..240)
        .filter(|&y| (0..320).any(|x| plain.pixel(x, y) != stamped.pixel(x, y)))
        .collect();
    assert!(!rows_changed.is_empty(), "the line was not drawn");
    assert!(
        rows_changed.iter().all(|&y| y >= 240 - 28),
        "rows {rows_changed:?}"
    );
    assert_eq!(
        render::acknowledgment_for(std::path::Path::new(
            "assets/garments/berkeley/Garments/tshirt/isotropic/tshirt.obj"
        ))
        .as_deref(),
        Some(render::BERKELEY_ACKNOWLEDGMENT)
    );
}

#[test]
fn a_resized_renderer_draws_the_new_size_and_refuses_a_zero_size() {
    let Some(mut r) = renderer(320, 240) else {
        return;
    };
    let f = preview::frame(&Measurements::preset(Preset::Child), 3);
    r.resize(200, 120).unwrap();
    let img = draw(&mut r, &f);
    assert_eq!((img.width, img.height), (200, 120));
    check_picture(&img).unwrap();
    assert!(matches!(r.resize(0, 10), Err(RenderError::BadSize { .. })));
}

#[test]
fn a_garment_with_nan_vertices_is_drawn_without_them_and_counted() {
    let Some(mut r) = renderer(160, 120) else {
        return;
    };
    let mut f = preview::frame(&Measurements::preset(Preset::Standard), 0);
    let g = f.garment.as_mut().unwrap();
    g.positions[0] = Vec3::NAN;
    let img = draw(&mut r, &f);
    check_picture(&img).unwrap();
    assert!(r.skipped_triangles() > 0);
    // A strain list of the wrong length is an error that says so.
    if let GarmentShading::Strain { eta, .. } = &mut f.garment.as_mut().unwrap().shading {
        eta.pop();
    }
    r.update(&f);
    let e = r.render().unwrap_err().to_string();
    assert!(e.contains("strain values"), "{e}");
}

#[test]
fn the_skeleton_overlay_draws_bones_over_the_body_only_when_asked() {
    let Some(mut r) = renderer(320, 240) else {
        return;
    };
    let f = preview::frame(&Measurements::preset(Preset::Standard), 0);
    let orange = |img: &Image| {
        img.rgba
            .chunks(4)
            .filter(|p| p[0] > 240 && (150..230).contains(&p[1]) && p[2] < 90)
            .count()
    };
    let plain = draw(&mut r, &f);
    r.options.skeleton = true;
    let with_bones = draw(&mut r, &f);
    assert_eq!(orange(&plain), 0);
    assert!(
        orange(&with_bones) > 200,
        "{} bone pixels",
        orange(&with_bones)
    );
}
