//! Standard against nonstandard 2D Haar as the lighting basis, on the grid of an `.iai`: the image error of the
//! top M′ lighting coefficients of each decomposition, against the full relight, over turning frames.
//!
//! Run: `cargo run --release -p relight --example standard_haar -- SCENE.iai MAP.exr [FRAMES [M′ ...]]`.
//!
//! Both bases are orthonormal per face, so a frame relit by the top M′ coefficients μ = H(L ΔΩ) of a basis H
//! equals brute force (eq. 3) under the lighting Hᵀ·top(μ): the experiment needs no lightmaps, only the `.iai`.
//! The error is eq. 16 (relative squared) against brute force with every coefficient, so it is the lighting
//! truncation's alone. The selection is the engine's area-weighted priority (luminance of |μ_k| times A_k, the
//! solid angle of the basis function's support) and, for comparison, plain magnitude. The frames turn the map
//! about +z by 360°/FRAMES each; the map is area-sampled on the grid.

#![allow(clippy::print_stdout)]

use haar2d::{Haar2d, StandardHaar2d};
use iai_io::{EnvLayout, EnvMap, IaiReader, Orientation, PictureOptions, SamplePolicy};
use relight::{
    Grid, GridSampler, LUMINANCE, Sampling, SphereGrid, brute_force_into, metrics,
    quadrature_weights,
};

/// A transform of one face in place.
type FaceTransform = Box<dyn Fn(&mut [f64])>;

/// One decomposition applied to every face: forward and inverse in place, and each coefficient's support.
struct Decomposition {
    forward: FaceTransform,
    inverse: FaceTransform,
    /// A_k: the solid angle of coefficient k's support (k over all faces).
    areas: Vec<f64>,
}

fn decompositions(grid: &Grid) -> Result<Vec<Decomposition>, Box<dyn std::error::Error>> {
    let n = grid.n() as usize;
    let omega = grid.solid_angles();
    let areas = |texels: &dyn Fn(usize) -> Vec<(usize, usize)>| -> Vec<f64> {
        (0..omega.len())
            .map(|k| {
                let base = k / (n * n) * n * n;
                texels(k % (n * n)).iter().map(|&(x, y)| omega[base + y * n + x]).sum()
            })
            .collect()
    };
    let nonstandard = Haar2d::new(n)?;
    let standard = StandardHaar2d::new(n)?;
    Ok(vec![
        Decomposition {
            areas: areas(&|k| nonstandard.support(k).texels().collect()),
            forward: Box::new(move |f| nonstandard.forward(f)),
            inverse: Box::new(move |f| nonstandard.inverse(f)),
        },
        Decomposition {
            areas: areas(&|k| standard.support(k).texels().collect()),
            forward: Box::new(move |f| standard.forward(f)),
            inverse: Box::new(move |f| standard.inverse(f)),
        },
    ])
}

/// The lighting weights L·ΔΩ (texels × RGB) kept to the top `terms` coefficients of `d` by `priority`.
fn truncated(
    d: &Decomposition,
    n: usize,
    weights: &[[f64; 3]],
    terms: usize,
    by_area: bool,
) -> Vec<[f64; 3]> {
    let m = weights.len();
    let face = n * n;
    let mut mu: Vec<Vec<f64>> = (0..3).map(|c| weights.iter().map(|w| w[c]).collect()).collect();
    for channel in &mut mu {
        channel.chunks_exact_mut(face).for_each(|f| (d.forward)(f));
    }
    let priority = |k: usize| {
        let lum: f64 = (0..3).map(|c| LUMINANCE[c] * mu[c][k].abs()).sum();
        if by_area { lum * d.areas[k] } else { lum }
    };
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| priority(b).total_cmp(&priority(a)).then(a.cmp(&b)));
    let mut keep = vec![false; m];
    order.iter().take(terms).for_each(|&k| keep[k] = true);
    for channel in &mut mu {
        for (v, &kept) in channel.iter_mut().zip(&keep) {
            if !kept {
                *v = 0.0;
            }
        }
        channel.chunks_exact_mut(face).for_each(|f| (d.inverse)(f));
    }
    (0..m).map(|i| [mu[0][i], mu[1][i], mu[2][i]]).collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let usage = "usage: standard_haar SCENE.iai MAP.exr [FRAMES [M' ...]]";
    let iai_path = args.next().ok_or(usage)?;
    let env_path = args.next().ok_or(usage)?;
    let frames: usize = args.next().map_or(Ok(8), |s| s.parse())?;
    let mut counts: Vec<usize> = args.map(|s| s.parse()).collect::<Result<_, _>>()?;
    if counts.is_empty() {
        counts = vec![50, 100, 200, 400];
    }
    let options = PictureOptions { negative: SamplePolicy::Clamp, ..PictureOptions::default() };
    let picture = iai_io::read_picture(&env_path, &options)?;
    let env = EnvMap::from_image(picture.image, EnvLayout::LatLong, Orientation::IDENTITY)?;
    let iai = IaiReader::open(&iai_path)?;
    let grid = Grid::from_direction_source(&iai.header().directions).ok_or("a grid .iai")?;
    let n = grid.n() as usize;
    let sampler = GridSampler::new(grid, &env, Sampling::Area)?;
    let bases = decompositions(&grid)?;
    println!("{iai_path} ({grid}, M = {}) under {env_path}, {frames} frames", grid.texel_count());
    println!(
        "| selection | M′ | nonstandard | standard | standard ÷ nonstandard | standard lower in |"
    );
    println!("|---|---:|---:|---:|---:|---:|");
    let mut radiance = vec![[0.0; 3]; grid.texel_count()];
    let mut full = vec![0.0f32; iai.covered_pixels() * 3];
    let mut approx = full.clone();
    // errors[selection][count][basis][frame]
    let mut errors = vec![vec![vec![Vec::new(); bases.len()]; counts.len()]; 2];
    for t in 0..frames {
        sampler.sample_into(std::f64::consts::TAU * t as f64 / frames as f64, &mut radiance)?;
        let weights = quadrature_weights(&grid, &radiance)?;
        brute_force_into(&iai, &weights, &mut full)?;
        for (s, by_area) in [true, false].into_iter().enumerate() {
            for (c, &terms) in counts.iter().enumerate() {
                for (b, basis) in bases.iter().enumerate() {
                    brute_force_into(
                        &iai,
                        &truncated(basis, n, &weights, terms, by_area),
                        &mut approx,
                    )?;
                    errors[s][c][b].push(metrics::image_error(&approx, &full)?);
                }
            }
        }
    }
    for (s, selection) in ["area", "magnitude"].into_iter().enumerate() {
        for (c, &terms) in counts.iter().enumerate() {
            let e = &errors[s][c];
            let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
            let lower = e[1].iter().zip(&e[0]).filter(|(st, ns)| st < ns).count();
            println!(
                "| {selection} | {terms} | {:.3e} | {:.3e} | {:.2} | {lower} of {frames} |",
                mean(&e[0]),
                mean(&e[1]),
                mean(&e[1]) / mean(&e[0])
            );
        }
    }
    Ok(())
}
