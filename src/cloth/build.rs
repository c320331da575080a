//! Building a [`Cloth`] from a garment: solver order, masses, edges, hinges, batches.

use super::*;

impl Cloth {
    /// Builds the simulation state of `g` (fabric density kg/m²).
    pub fn new(g: &Garment, density: f32, settings: SolverSettings) -> Cloth {
        let (settings, clamped) = settings.sanitized();
        let density = if density.is_finite() && density > 0.0 {
            density
        } else {
            0.15
        };
        let n = g.positions.len();
        let tri_uv = sewable_rest(g, settings.strain_limit);
        // Gauss-Seidel order: top to bottom (by initial height), so one sweep carries the
        // support of a hanging garment (shoulders) down to the hem.
        // Slivers (rest quality under MIN_QUALITY) are left out of the solver: their F is
        // ill-conditioned (a 1e-4 sliver reads η = 2900 after a 0.1 mm wobble, and the
        // strain limit then flings its corners). Their edges stay, held by the triangles
        // beside them; their area, a 1e-4 share, is lost to the masses.
        let mut order: Vec<u32> = (0..g.triangles.len() as u32)
            .filter(|&t| TriRest::new(tri_uv[t as usize]).is_some_and(|r| r.quality >= MIN_QUALITY))
            .collect();
        let degenerate_triangles = g.triangles.len() - order.len();
        // The built shape, not where the garment happens to be: a fitted garment's order
        // and bending rest are those of the garment as made.
        let built = g.built_shape();
        let height = |t: u32| {
            let tri = g.triangles[t as usize];
            tri.iter().map(|&i| built[i as usize].y).sum::<f32>()
        };
        order.sort_by(|&a, &b| height(b).total_cmp(&height(a)));
        let mut tris = Vec::with_capacity(order.len());
        let mut rest = Vec::with_capacity(order.len());
        let mut uvs: Vec<[Vec2; 3]> = Vec::with_capacity(order.len());
        for &t in &order {
            let t = t as usize;
            tris.push(g.triangles[t]);
            rest.push(TriRest::new(tri_uv[t]).unwrap());
            uvs.push(tri_uv[t]);
        }
        let mut mass = vec![0.0f32; n];
        for (t, r) in tris.iter().zip(&rest) {
            for &i in t {
                mass[i as usize] += r.area * density / 3.0;
            }
        }
        let w = mass
            .iter()
            .map(|&m| if m > 0.0 { 1.0 / m } else { 0.0 })
            .collect();
        // Edges → triangles, for hinges and long edges (build time only). The slivers
        // count here: an edge only they had (on a border) stays a constraint.
        let (mut etris, mut euvs) = (tris.clone(), uvs.clone());
        for (t, tri) in g.triangles.iter().enumerate() {
            if TriRest::new(tri_uv[t]).is_some_and(|r| r.quality < MIN_QUALITY) {
                etris.push(*tri);
                euvs.push(tri_uv[t]);
            }
        }
        let (tris_all, uvs) = (etris, euvs);
        let mut edges: Vec<(u32, u32, u32)> = Vec::with_capacity(tris_all.len() * 3);
        for (t, tri) in tris_all.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                edges.push((a.min(b), a.max(b), t as u32));
            }
        }
        edges.sort_unstable();
        let mut hinges = Vec::new();
        let mut lens = Vec::new();
        let mut edge_list = Vec::new();
        let mut i = 0;
        while i < edges.len() {
            let mut j = i + 1;
            while j < edges.len() && edges[j].0 == edges[i].0 && edges[j].1 == edges[i].1 {
                j += 1;
            }
            let (a, b, t1) = edges[i];
            let len = {
                let tri = tris_all[t1 as usize];
                let ka = tri.iter().position(|&v| v == a).unwrap();
                let kb = tri.iter().position(|&v| v == b).unwrap();
                uvs[t1 as usize][ka].distance(uvs[t1 as usize][kb])
            };
            lens.push(len);
            edge_list.push([a, b]);
            if j - i == 2 {
                let t2 = edges[i + 1].2;
                if let Some(mut h) = flat_hinge(a, b, &tris_all, &uvs, t1 as usize, t2 as usize) {
                    // Bending keeps the garment's built dihedral (seams, the shoulder line,
                    // round tubes); a flat pattern's built shape is flat. Unfolding built
                    // folds to the flat material distance would fight the strain limits,
                    // since a cross-edge distance can also be met by stretching.
                    let across = built[h.c as usize].distance(built[h.d as usize]);
                    if across > 1e-9 && across < h.rest {
                        h.rest = across;
                    }
                    hinges.push(h);
                }
            }
            i = j;
        }
        let mean_edge = if lens.is_empty() {
            0.01
        } else {
            lens.iter().sum::<f32>() / lens.len() as f32
        };
        let self_col = settings
            .self_collision
            .then(|| self_collision::SelfCollision::new(n, &tris, SELF_RADIUS * mean_edge));
        // Only where the garment is well over the coarse level's size.
        let want_coarse = n > COARSE_ABOVE;
        let coarse = want_coarse
            .then(|| {
                let stretch = COARSE_STRETCH * settings.strain_limit[1];
                coarse::CoarseLevel::new(g, COARSE_VERTICES, stretch)
            })
            .and_then(|r| r.map_err(|e| eprintln!("coarse level not built: {e}")).ok());
        let ntri = tris.len();
        let mut vert_tri_start = vec![0u32; n + 1];
        for t in &tris {
            for &i in t {
                vert_tri_start[i as usize + 1] += 1;
            }
        }
        for i in 0..n {
            vert_tri_start[i + 1] += vert_tri_start[i];
        }
        let mut fill = vert_tri_start.clone();
        let mut vert_tris = vec![0u32; ntri * 3];
        for (k, t) in tris.iter().enumerate() {
            for &i in t {
                vert_tris[fill[i as usize] as usize] = k as u32;
                fill[i as usize] += 1;
            }
        }
        let mut edge_order: Vec<usize> = (0..edge_list.len()).collect();
        let ey = |e: &[u32; 2]| built[e[0] as usize].y + built[e[1] as usize].y;
        edge_order.sort_by(|&a, &b| ey(&edge_list[b]).total_cmp(&ey(&edge_list[a])));
        let edge_order = interleave(&edge_order, |k| edge_list[k]);
        let hinge_order: Vec<usize> = (0..hinges.len()).collect();
        let hinges: Vec<Hinge> = interleave(&hinge_order, |k| [hinges[k].c, hinges[k].d])
            .into_iter()
            .map(|k| hinges[k])
            .collect();
        let edges: Vec<[u32; 2]> = edge_order.iter().map(|&k| edge_list[k]).collect();
        let edge_rest: Vec<f32> = edge_order.iter().map(|&k| lens[k]).collect();
        let (edge_batches, hinge_batches) = {
            let pairs: Vec<[u32; 2]> = hinges.iter().map(|h| [h.d, h.c]).collect();
            let rest: Vec<f32> = hinges.iter().map(|h| h.rest).collect();
            (
                distance::Batches::new(&edges, &edge_rest, n),
                distance::Batches::new(&pairs, &rest, n),
            )
        };
        let long_edges = edge_list
            .iter()
            .zip(&lens)
            .filter(|(_, &l)| l > 0.025)
            .map(|(e, _)| *e)
            .collect();
        Cloth {
            x: g.positions.clone(),
            v: vec![Vec3::ZERO; n],
            w,
            tris,
            tri_source: order,
            rest,
            edge_batches,
            hinge_batches,
            padded: distance::Padded::default(),
            long_edges,
            eta: vec![[1.0, 1.0]; ntri],
            settings,
            timers: StageTimers::default(),
            nan_rollbacks: 0,
            clamped_settings: clamped,
            bad_collider_frames: 0,
            speed_clamps: 0,
            degenerate_triangles,
            x0: g.positions.clone(),
            contact: vec![(0.0, Vec3::ZERO, Vec3::ZERO); n],
            last_good_x: g.positions.clone(),
            last_good_v: vec![Vec3::ZERO; n],
            pre_final: vec![Vec3::ZERO; n],
            self_col,
            coarse,
            driver: None,
            caps0: Vec::new(),
            caps1: Vec::new(),
            near: vec![0; n],
            body: body::BodySurface::default(),
            mesh_contact: vec![contact::MeshContact::NEW; n],
            mesh_plane: vec![NO_PLANE; n],
            plane_disp: vec![Vec3::ZERO; n],
            grid_search: true,
            mesh_only: false,
            nsub: 1,
            limit_left: 0,
            rigid_jumps: 0,
            global: limit::GlobalLimit::default(),
            counts: CollisionCounts::default(),
            mean_edge,
            w_solve: vec![0.0; n],
            vert_tri_start,
            vert_tris,
            stamp: vec![0; ntri],
            stamp_gen: 0,
            active: Vec::with_capacity(ntri),
            next_active: Vec::with_capacity(ntri),
            last_substep: false,
        }
    }

    /// Garment `g` shown on the simulation of `coarse`, the same garment at fewer
    /// vertices, through `emb` (each of `g`'s vertices on a triangle of `coarse`; see
    /// [`embedded`]).
    pub fn embedded(
        g: &Garment,
        coarse: Garment,
        emb: crate::garment::resample::Embedding,
        density: f32,
        settings: SolverSettings,
    ) -> Cloth {
        let mut c = Cloth::new(g, density, settings);
        c.driver = Some(Box::new(embedded::Driver::new(
            coarse, emb, density, c.settings,
        )));
        c
    }
}

/// The material rest of each triangle, except where the garment as built (sewn) is already
/// outside the strain limits: there the rest is stretched, along the built shape's own
/// principal directions, just enough to hold it within 90% of the limits.
///
/// Real patterns are not sewn exactly. A Berkeley T-shirt's own drape has 2.9% of its
/// triangles outside ±10% of its pattern (sleeve caps gathered into the armhole, down to
/// 0.80): no shape meets those limits, and a limiter that tries spreads the violation
/// to the neighbours frame after frame. Where the built shape is within the limits
/// (every procedural garment), the rest is the material one unchanged.
pub(crate) fn sewable_rest(g: &Garment, limit: [f32; 2]) -> Vec<[Vec2; 3]> {
    let built = g.built_shape();
    let (lo, hi) = (1.0 + limit[0], 1.0 + limit[1]);
    let (lo_t, hi_t) = (1.0 + 0.9 * limit[0], 1.0 + 0.9 * limit[1]);
    g.triangles
        .iter()
        .zip(&g.tri_uv)
        .map(|(tri, &uv)| {
            let Some(r) = TriRest::new(uv) else {
                return uv;
            };
            let [a, b, c] = tri.map(|i| built[i as usize]);
            let (f0, f1) = r.deformation(b - a, c - a);
            let (s1, s2, v1) = strain::svd32(f0, f1);
            if (s1 <= hi && s2 >= lo) || !(s1.is_finite() && s2 > 1e-3) {
                return uv;
            }
            // Rest' = S · rest with S = V diag(σ/σc) Vᵀ: F' = F·S⁻¹ has the clamped σc.
            let v2 = Vec2::new(-v1.y, v1.x);
            let k1 = s1 / s1.clamp(lo_t, hi_t);
            let k2 = s2 / s2.clamp(lo_t, hi_t);
            let stretch = |d: Vec2| v1 * (k1 * v1.dot(d)) + v2 * (k2 * v2.dot(d));
            [
                uv[0],
                uv[0] + stretch(uv[1] - uv[0]),
                uv[0] + stretch(uv[2] - uv[0]),
            ]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strains(g: &Garment, uv: &[[Vec2; 3]]) -> Vec<(f32, f32)> {
        let b = g.built_shape();
        g.triangles
            .iter()
            .zip(uv)
            .map(|(t, &uv)| {
                let r = TriRest::new(uv).unwrap();
                let [p, q, s] = t.map(|i| b[i as usize]);
                let (f0, f1) = r.deformation(q - p, s - p);
                let (s1, s2, _) = strain::svd32(f0, f1);
                (s1, s2)
            })
            .collect()
    }

    #[test]
    fn a_garment_sewn_within_the_limits_keeps_its_material_rest() {
        let g = crate::garment::procedural::sheet(6, 1.0, Vec3::ZERO);
        assert_eq!(sewable_rest(&g, [-0.1, 0.1]), g.tri_uv);
    }

    #[test]
    fn a_garment_sewn_thirty_percent_wider_than_its_pattern_gets_a_rest_it_can_meet() {
        let mut g = crate::garment::procedural::sheet(6, 1.0, Vec3::ZERO);
        g.built = g
            .positions
            .iter()
            .map(|p| Vec3::new(1.3 * p.x, p.y, p.z))
            .collect();
        assert!(strains(&g, &g.tri_uv).iter().all(|&(s1, _)| s1 > 1.25));
        let rest = sewable_rest(&g, [-0.1, 0.1]);
        for (s1, s2) in strains(&g, &rest) {
            assert!(s1 <= 1.1 && s2 >= 0.9, "η = ({s1}, {s2})");
        }
    }
}
