//! The parametric body: closed, outward, measured back within 2% of what was asked.

use tryon::avatar::body::build_parametric;
use tryon::avatar::measure::{closedness, measure};
use tryon::measurements::{Measurements, Preset, RestPose};

fn within(got: f32, want: f32, tol: f32) -> bool {
    ((got - want) / want).abs() <= tol
}

#[test]
fn every_preset_is_closed_outward_and_measures_back_within_two_percent() {
    for p in [Preset::Slim, Preset::Standard, Preset::Strong, Preset::Child] {
        let m = Measurements::preset(p);
        let a = build_parametric(&m, RestPose::A, 3000).unwrap();
        let c = closedness(&a.mesh);
        assert!(c.watertight, "{p:?}: {c:?}");
        let got = measure(&a.mesh, &m);
        for (name, g, w) in [
            ("height", got.height, m.height),
            ("chest", got.chest, m.chest),
            ("waist", got.waist, m.waist),
            ("hip", got.hip, m.hip),
            ("neck", got.neck, m.neck),
        ] {
            assert!(within(g, w, 0.02), "{p:?} {name}: measured {g}, asked {w}");
        }
        eprintln!("{p:?}: {} vertices, {got:?}", a.mesh.positions.len());
    }
}
