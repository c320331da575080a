//! `tryon fit`: garment transfer with grade preservation (see `tryon::fit`).

use crate::fit::cases::{self, CaseSize};
use crate::fit::sources::{BodySpec, PoseSpec};
use crate::fit::{fit as run_fit, output, Body, FitOptions};
use crate::garment::procedural::GarmentKind;
use crate::garment::Grade;
use clap::Parser;
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    about = "Garment transfer with grade preservation: fit a garment made for a reference body onto a target body of another shape and pose",
    after_help = "Bodies: slim | standard | strong | child | measurements:height=1.7,chest=0.92,... | makehuman[:DIR] | FILE.glb\nPoses: rest | tpose | FILE.bvh[@FRAME] | FILE.mcap[@FRAME]\nGarments: tshirt | long-sleeve | pants | skirt (cut for the reference body, --grade) or a garment file"
)]
struct FitArgs {
    /// Print the named cases, one per line, and exit.
    #[arg(long)]
    list_cases: bool,
    /// Run a named case (the paper's experiments).
    #[arg(long, conflicts_with_all = ["garment", "reference_body", "target_body"])]
    case: Option<String>,
    /// Garment kind or file.
    #[arg(long)]
    garment: Option<String>,
    /// Grade of a procedural garment.
    #[arg(long, default_value = "M")]
    grade: String,
    /// The body the garment was made for (default: standard; makehuman for a `.mhclo`
    /// garment, which is bound to that body).
    #[arg(long)]
    reference_body: Option<String>,
    #[arg(long, default_value = "rest")]
    reference_pose: String,
    #[arg(long)]
    target_body: Option<String>,
    #[arg(long, default_value = "rest")]
    target_pose: String,
    /// Output folder (fitted OBJ, stress-map PNG, report JSON).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the report as one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Garment resolution (procedural garments; cases use 1500).
    #[arg(long, default_value_t = 1500)]
    garment_vertices: usize,
    /// Parametric body resolution.
    #[arg(long, default_value_t = 4000)]
    body_vertices: usize,
    /// Restore steps (default: from the largest joint change).
    #[arg(long, value_parser = super::count::<usize, 1, {crate::fit::MAX_RESTORE_STEPS as u64}>)]
    restore_steps: Option<usize>,
    /// Never thin the tr-body.
    #[arg(long)]
    no_slenderize: bool,
    /// No twist compensation: the alignment, and a BVH pose, by swing alone (the paper's
    /// Fig. 4 without it).
    #[arg(long)]
    no_twist: bool,
}

fn finish(
    report_json: serde_json::Value,
    fitted: bool,
    failure: Option<String>,
    json: bool,
) -> anyhow::Result<()> {
    if json {
        println!("{report_json}");
    } else {
        println!("{}", serde_json::to_string_pretty(&report_json)?);
    }
    if fitted {
        Ok(())
    } else {
        anyhow::bail!(
            "the garment did not fit: {}",
            failure.unwrap_or_else(|| "see the report".into())
        )
    }
}

pub fn fit(argv: Vec<String>) -> anyhow::Result<()> {
    let a: FitArgs = super::parse(argv)?;
    crate::progress::set_quiet(a.json);
    if a.list_cases {
        super::print_lines(cases::CASES.iter().map(|(name, _)| name));
        return Ok(());
    }
    let size = CaseSize {
        garment_vertices: a.garment_vertices,
        body_vertices: a.body_vertices,
    };
    if let Some(case) = &a.case {
        let out = a
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("fit-out").join(case));
        let rep = cases::run(case, size, true)?;
        if let Some(why) = &rep.skipped {
            eprintln!("fit: case {case} skipped: {why}");
            let v = serde_json::to_value(&rep)?;
            if a.json {
                println!("{v}");
            }
            return Ok(());
        }
        for (stem, o) in &rep.outcomes {
            let files = output::write_all(o, &out, stem)?;
            eprintln!("fit: wrote {}", files.join(", "));
        }
        if rep.outcomes.len() > 1 {
            let stems: Vec<&str> = rep.outcomes.iter().map(|(s, _)| s.as_str()).collect();
            match output::write_contact_sheet(&out, &stems) {
                Ok(p) => eprintln!("fit: wrote {}", p.display()),
                Err(e) => eprintln!("warning: fit: no contact sheet: {e}"),
            }
        }
        let summary = out.join("case.json");
        std::fs::write(&summary, serde_json::to_string_pretty(&rep)?)?;
        let fitted = rep.main.fitted && rep.loop_within_5mm.unwrap_or(true);
        let failure = rep.main.failure.clone();
        return finish(serde_json::to_value(&rep)?, fitted, failure, a.json);
    }
    let (Some(garment), Some(target)) = (&a.garment, &a.target_body) else {
        anyhow::bail!("give --case NAME, or --garment G --target-body T (see --help)");
    };
    let out = a
        .out
        .clone()
        .ok_or_else(|| anyhow::anyhow!("--out DIR is required"))?;
    let is_mhclo = garment.to_ascii_lowercase().ends_with(".mhclo");
    let reference = a
        .reference_body
        .clone()
        .unwrap_or_else(|| if is_mhclo { "makehuman" } else { "standard" }.to_string());
    let r_spec = BodySpec::parse(&reference)?;
    let t_spec = BodySpec::parse(target)?;
    eprintln!(
        "fit: building bodies {} and {}",
        r_spec.name(),
        t_spec.name()
    );
    let r_av = r_spec.build(a.body_vertices)?;
    let t_av = t_spec.build(a.body_vertices)?;
    let r = Body::at_rest(&r_spec.name(), r_av);
    let r = {
        let p = PoseSpec::parse(&a.reference_pose)?.resolve_with(&r.rest, !a.no_twist)?;
        r.posed(p)
    };
    let t = Body::at_rest(&t_spec.name(), t_av);
    let t = {
        let p = PoseSpec::parse(&a.target_pose)?.resolve_with(&t.rest, !a.no_twist)?;
        t.posed(p)
    };
    let mut ack = None;
    let g = if let Some(kind) = GarmentKind::parse(garment) {
        let grade = Grade::parse(&a.grade)
            .ok_or_else(|| anyhow::anyhow!("--grade `{}` is not one of S, M, L, XL", a.grade))?;
        let BodySpec::Parametric(m) = &r_spec else {
            anyhow::bail!("a procedural garment is cut for a parametric reference body; give --reference-body as a preset or measurements");
        };
        if a.reference_pose != "rest" {
            anyhow::bail!("a procedural garment is cut in the reference body's rest pose; use --reference-pose rest");
        }
        crate::garment::procedural::build(kind, grade, m, a.garment_vertices)?
    } else {
        let path = PathBuf::from(garment);
        // A .mhclo is bound to the MakeHuman body: on the reference MakeHuman body it is
        // worn as bound; anything else (and a .mhclo on another body) is hung on the
        // reference body's rest skeleton. A garment fitted by tryon is on its body already.
        let body = match &r_spec {
            BodySpec::MakeHuman(dir) => Some(dir.join("base.obj")),
            // The garment library's own message names a scene's `body.file`; here the
            // way to give the body is a flag.
            _ if is_mhclo => Some(crate::assets::find("bodies/makehuman/base.obj").ok_or_else(|| {
                anyhow::anyhow!(
                    "{garment}: a .mhclo garment is bound to the MakeHuman body: give --reference-body makehuman:DIR (the folder of base.obj), or --assets DIR with bodies/makehuman/base.obj"
                )
            })?),
            _ => None,
        };
        let loaded = crate::garment::load_with(
            &path,
            &crate::garment::LoadOptions {
                body,
                ..Default::default()
            },
        )?;
        let mut g = loaded.garment;
        let bound = loaded.kind == crate::garment::FileKind::Mhclo
            && matches!(r_spec, BodySpec::MakeHuman(_));
        if loaded.kind.needs_placing() && !bound {
            crate::scene::place_on_body(
                &mut g,
                &r.rest,
                Some(&r.avatar.mesh),
                crate::scene::legwear_by_name(&path),
            );
        }
        ack = crate::render::acknowledgment_for(&path);
        g
    };
    let opts = FitOptions {
        restore_steps: a.restore_steps,
        slenderize: !a.no_slenderize,
        twist: !a.no_twist,
        progress: true,
        ..FitOptions::default()
    };
    let outcome = run_fit(&g, &r, &t, &opts)?;
    let files = output::write_all(&outcome, &out, "fitted")?;
    if ack.is_some() {
        // Berkeley garments: the acknowledgment goes on the image.
        let png = out.join("fitted-stress.png");
        if let Err(e) = output::write_stress_png(&outcome, &png, ack) {
            eprintln!("fit: stress map not written: {e}");
        }
    }
    eprintln!("fit: wrote {}", files.join(", "));
    finish(
        serde_json::to_value(&outcome.report)?,
        outcome.report.fitted,
        outcome.report.failure.clone(),
        a.json,
    )
}
