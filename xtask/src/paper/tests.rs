//! Tests of the paper's experiments: the whole `cargo xtask paper` pipeline at the smoke scale (16² images,
//! N = 4 and 8, 3 frames) in a temporary folder — capture, lightmaps, every experiment, every plot and figure,
//! the report — and the one-pass SH errors against relight's.

use capture::{Bars, Scale};
use relight::Priority;

use super::config::{SCENES, SEQUENCES};
use super::method::Method;
use super::samples::{AREA, Choice, Key, Metric};
use super::{PaperConfig, run};

#[test]
fn smoke_pipeline_writes_everything_and_errors_fall() -> anyhow::Result<()> {
    let dir = tempfile::tempdir()?;
    let config = PaperConfig::new(Scale::Smoke, &crate::repo_root()).with_out_dir(dir.path());
    let outcome = run(&config, Bars::Hidden)?;

    let report = std::fs::read_to_string(&outcome.report)?;
    for heading in [
        "Headline",
        "Fig. 13",
        "Fig. 14",
        "Fig. 15",
        "Selection schemes",
        "Run time",
        "Image figures",
        "Is the control accurate enough? (triangulation)",
        "Where the area light is: Fig. 18 made fair",
        "Does the control converge?",
        "Every method at equal frame time and equal bytes",
        "Best per storage budget",
    ] {
        assert!(report.contains(heading), "report lacks {heading}");
    }
    let names: Vec<String> = outcome
        .plots
        .iter()
        .map(|p| p.file_name().unwrap_or_default().to_string_lossy().into_owned())
        .collect();
    for name in [
        "fig13.png",
        "fig14.png",
        "selection.png",
        "fig15.png",
        "pareto.png",
        "floor_n64.png",
        "pareto_bytes.png",
    ] {
        assert!(names.iter().any(|n| n == name), "no {name} among {names:?}");
    }
    let montages: Vec<&std::path::Path> =
        outcome.figure_results.iter().map(|f| f.montage.as_path()).collect();
    for path in outcome.plots.iter().map(|p| p.as_path()).chain(montages.iter().copied()) {
        let bytes = std::fs::read(path)?;
        assert!(bytes.starts_with(b"\x89PNG"), "{} is not a PNG", path.display());
        assert!(
            report.contains(&*path.strip_prefix(dir.path())?.to_string_lossy()),
            "report does not show {}",
            path.display()
        );
    }
    assert_eq!(montages.len(), 4, "Figs. 1, 16, 17, 18");
    let csv = std::fs::read_to_string(&outcome.csv)?;
    assert!(csv.lines().count() > 100 && csv.contains("eq16_image") && csv.contains("total_ms"));
    // The controls' triangulation: both grids at the main N, and TEAPOT's grids at N and 2N.
    assert!(csv.contains("control_error_grids") && csv.contains("control_error_resolutions"));
    assert!(csv.contains("control_convergence"), "no convergence check");
    assert!(csv.contains("stored_bytes") && csv.contains(",PCA,"), "no bytes or PCA");
    assert!(report.contains("isocube vs cube map at N ="), "no triangulation rows");
    assert!(
        report.contains("cube-face centre") && report.contains("cube corner"),
        "no placement rows"
    );
    let params: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&outcome.params)?)?;
    assert!(params["git_revision"].is_string() && params["machine"]["threads"].as_u64() >= Some(1));
    // The resources are measured once and both files state them: the disk counts every set and every `.iai`.
    assert_eq!(params["disk_bytes"].as_u64(), Some(outcome.disk_bytes));
    assert_eq!(params["machine"]["peak_resident_bytes"].as_u64(), outcome.peak_resident_bytes);
    let mut used: u64 =
        outcome.lmaps.iter().map(|l| std::fs::metadata(&l.path).map_or(0, |m| m.len())).sum();
    for entry in std::fs::read_dir(dir.path().join("data"))? {
        let folder = entry?.path();
        if folder.file_name().is_some_and(|n| n.to_string_lossy().starts_with("iai-")) {
            for file in std::fs::read_dir(&folder)? {
                let file = file?.path();
                if file.extension().is_some_and(|e| e == "iai") {
                    used += std::fs::metadata(&file)?.len();
                }
            }
        }
    }
    assert!(
        used > 0 && outcome.disk_bytes > used,
        "{} bytes for {used} of sets and IAIs",
        outcome.disk_bytes
    );
    if cfg!(target_os = "linux") {
        assert!(outcome.peak_resident_bytes.is_some_and(|b| b > 0), "no peak resident set");
    }

    // Errors fall as coefficients rise: every coefficient (brute force) is no worse than the first count.
    let r = &outcome.results;
    let m = config.coefficient_count();
    for scene in SCENES {
        for lighting in SEQUENCES {
            for method in [Method::IsoSw, Method::Csw] {
                let key = |choice| Key::image(scene, lighting, method, config.n, choice);
                let full = r.mean(&key(Choice::All), m).expect("brute-force floor");
                for s in Priority::ALL {
                    let curve = r.curve(&key(Choice::Scheme(s)));
                    assert!(curve.len() >= 5, "{scene} {lighting} {method:?} {s:?}: {curve:?}");
                    // A truncation can land closer to the control than the full relight (the grid's
                    // discretisation error dominates at N = 4), but never every truncation.
                    let worst = curve.iter().map(|p| p.1).fold(0.0, f64::max);
                    assert!(
                        full <= worst,
                        "{scene} {lighting} {method:?} {s:?}: {full} vs {curve:?}"
                    );
                }
                // The paper's scheme: the error falls from the first count to the last and to every coefficient.
                let area = r.curve(&key(AREA));
                let (first, last) = (area[0].1, area[area.len() - 1].1);
                assert!(last <= first, "{scene} {lighting} {method:?}: {area:?}");
                assert!(full <= first, "{scene} {lighting} {method:?}: floor {full} above {first}");
            }
            // PCA and CPCA: every count up to the set's components, falling to their error, and timed.
            for (method, rank) in
                [(Method::Pca, config.pca_rank), (Method::Cpca, config.cpca.components())]
            {
                let curve = r.curve(&Key::image(scene, lighting, method, config.n, Choice::Rank));
                let last = curve.last().copied();
                assert!(curve.len() >= 2 && last.map(|p| p.0) == Some(rank as f64), "{curve:?}");
                assert!(last.map(|p| p.1) <= Some(curve[0].1), "{method:?} {scene}: {curve:?}");
                assert!(
                    r.timings.iter().any(|t| t.method == method && t.lighting == lighting),
                    "{method:?} not timed"
                );
            }
            let sh = r.curve(&Key::image(scene, lighting, Method::Sh, config.n, Choice::Degree));
            assert!(
                sh.len() >= 3 && sh.last().map(|p| p.1) <= Some(sh[0].1),
                "SH {scene} {lighting}: {sh:?}"
            );
        }
    }
    // The lighting error on a grid's own samples falls to 0 with every coefficient (the transform is exact).
    for lighting in SEQUENCES {
        for method in [Method::IsoSw, Method::Csw] {
            for s in [Priority::Area, Priority::Magnitude] {
                let key = Key::new(
                    "",
                    lighting,
                    method,
                    config.n,
                    Choice::Scheme(s),
                    Metric::LightingGrid,
                );
                let curve = r.curve(&key);
                let full = r.mean(&key, m).expect("all coefficients");
                assert!(full < 1e-9 && full < curve[0].1, "{lighting} {method:?} {s:?}: {curve:?}");
            }
        }
    }
    Ok(())
}

/// Fig. 13's one-pass SH errors equal relight's eq. 15 of the same prefix terms.
#[test]
fn sh_errors_match_relight_lighting_error() -> anyhow::Result<()> {
    use iai_io::{EnvLayout, EnvMap, Orientation};
    use relight::{Grid, LightingBasis, Projector, Sampling, SphereGrid, metrics::lighting_error};
    let grid = Grid::isocube(4)?;
    let basis = LightingBasis::Sh { order: 3, quadrature: grid };
    let sky = EnvMap::from_fn(EnvLayout::LatLong, 64, 32, Orientation::IDENTITY, |d| {
        [1.0 + 5.0 * d[2].max(0.0) as f32, 1.0, 0.5 + d[0].abs() as f32]
    })?;
    let projector = Projector::new(&basis, &sky, Sampling::Area)?;
    let lighting = projector.project(0.3)?;
    let sh = projector.transform().sh_basis().expect("an SH basis");
    let counts = [1, 4, 9, 16];
    assert_eq!(grid.texel_count(), lighting.radiance().len());
    let ours = super::experiments::sh_errors(
        sh,
        lighting.coefficients(),
        &counts,
        &grid.centers(),
        lighting.radiance(),
    );
    let all = lighting.all_terms();
    for (&c, e) in counts.iter().zip(ours) {
        let theirs = lighting_error(projector.transform(), &lighting, &all[..c])?;
        assert!((e - theirs).abs() <= 1e-9 * theirs + 1e-15, "{c}: {e} vs {theirs}");
    }
    Ok(())
}
