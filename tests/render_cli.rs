//! The render commands end to end, through their library entry points.

mod gate;

use tryon::measurements::{Measurements, Preset};
use tryon::render::sequence::{render_sequence, PreviewSource};
use tryon::render::{self, Renderer};
use tryon::simulate::{snapshot, SnapshotOptions};

fn adapter_here() -> bool {
    gate::adapter()
}

fn options(scene: Option<&str>, out: &std::path::Path) -> SnapshotOptions {
    SnapshotOptions {
        scene: scene.map(String::from),
        frame: 0,
        out: out.to_path_buf(),
        width: 400,
        height: 300,
        body: None,
        stress_map: true,
        skeleton: false,
    }
}

#[test]
fn a_snapshot_of_the_default_scene_is_a_real_picture() {
    if !adapter_here() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.png");
    snapshot(&options(None, &out)).unwrap();
    let img = render::read_png(&out).unwrap();
    assert_eq!((img.width, img.height), (400, 300));
    render::check_picture(&img).unwrap();
    let e = snapshot(&options(Some("nope"), &out)).unwrap_err();
    assert!(e.to_string().contains("scene `nope`"), "{e}");
}

#[test]
fn a_headless_sequence_writes_every_frame_and_a_contact_sheet() {
    let mut r = match Renderer::new_headless(160, 120) {
        Ok(r) => r,
        Err(render::RenderError::NoAdapter(why)) => {
            gate::skip::<()>("TRYON_REQUIRE_GPU", &why);
            return;
        }
        Err(e) => panic!("{e}"),
    };
    let dir = tempfile::tempdir().unwrap();
    let mut src = PreviewSource {
        measurements: Measurements::preset(Preset::Slim),
        next: 0,
        frames: Some(3),
    };
    let s = render_sequence(&mut r, &mut src, dir.path()).unwrap();
    assert_eq!(s.frames, 3);
    for k in 0..3 {
        let f = render::read_png(&dir.path().join(format!("frame_{k:04}.png"))).unwrap();
        render::check_picture(&f).unwrap();
    }
    let sheet = render::read_png(&s.contact_sheet).unwrap();
    assert!(sheet.width > 2 * 160 && sheet.height > 2 * 120);
    // Frames of a moving body differ below the text line.
    let a = render::read_png(&dir.path().join("frame_0000.png")).unwrap();
    let b = render::read_png(&dir.path().join("frame_0002.png")).unwrap();
    let moved = (20..120)
        .flat_map(|y| (0..160).map(move |x| (x, y)))
        .filter(|&(x, y)| a.pixel(x, y) != b.pixel(x, y))
        .count();
    assert!(moved > 30, "only {moved} pixels changed");
}
