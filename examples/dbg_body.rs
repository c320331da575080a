use tryon::avatar::body::build_parametric;
use tryon::avatar::measure::*;
use tryon::measurements::*;
fn main() {
    let m = Measurements::preset(Preset::Slim);
    let a = build_parametric(&m, RestPose::A, 3000).unwrap();
    let lm = m.landmarks();
    let y = lm.neck_y + 0.005;
    let mesh = &a.mesh;
    let mut cnt = std::collections::HashMap::new();
    let mut ntri = 0;
    for t in &mesh.triangles {
        let mut c = vec![];
        for k in 0..3 { let (p, q) = (t[k], t[(k+1)%3]); if (mesh.positions[p as usize].y >= y) != (mesh.positions[q as usize].y >= y) { c.push((p.min(q), p.max(q))); } }
        if !c.is_empty() { ntri += 1; assert_eq!(c.len(), 2); for e in c { *cnt.entry(e).or_insert(0) += 1; } }
    }
    let bad: Vec<_> = cnt.iter().filter(|(_, &n)| n != 2).collect();
    println!("crossing tris {ntri}, nodes {}, bad {:?}", cnt.len(), bad);
}
