//! Runs each batch lookup (isocube and cube map, f32 and f64, N = 32) once over the same random unit vectors, and the
//! texel centres of the texels found (isocube: one by one and by the batch `texel_centers`),
//! for counting instructions, which unlike times do not depend on what else the machine is doing:
//!
//! ```text
//! cargo build --release -p isocube --example batch_lookup
//! valgrind --tool=callgrind --callgrind-out-file=cg.out target/release/examples/batch_lookup 65536 portable
//! callgrind_annotate --inclusive=yes cg.out | grep -E 'texel|centres'
//! ```
//!
//! The first argument is the number of directions (default 65536); divide the counts by it. The second chooses the
//! isocube's batch kernel: `portable`, or `best` (the default: AVX2 + FMA where the CPU has them; under valgrind, where
//! valgrind emulates them).
use glam::{DVec3, Vec3};
use rand::{RngExt, SeedableRng};
use std::hint::black_box;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let count: usize = std::env::args().nth(1).map(|a| a.parse()).transpose()?.unwrap_or(1 << 16);
    let kernel = match std::env::args().nth(2).as_deref() {
        None | Some("best") => isocube::Kernel::best(),
        Some("portable") => isocube::Kernel::portable(),
        Some(other) => return Err(format!("unknown kernel {other:?}: portable or best").into()),
    };
    eprintln!("isocube kernel: {}", kernel.name());
    let mut rng = rand_pcg::Pcg64::seed_from_u64(2007);
    let mut dirs = Vec::with_capacity(count);
    while dirs.len() < count {
        let d = DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if (1e-6..=1.0).contains(&d.length_squared()) {
            dirs.push(d.normalize());
        }
    }
    let dirs32: Vec<Vec3> = dirs.iter().map(|d| d.as_vec3()).collect();
    let iso = isocube::Isocube::new(32)?;
    let cube = cubemap::Cubemap::new(32)?;
    let mut out = vec![0u32; count];
    iso.texels_with(kernel, black_box(&dirs32), &mut out)?;
    black_box(&out);
    cube.texels(black_box(&dirs32), &mut out)?;
    black_box(&out);
    let mut iso_texels = vec![0u32; count];
    iso.texels_f64_with(kernel, black_box(&dirs), &mut iso_texels)?;
    let mut cube_texels = vec![0u32; count];
    cube.texels_f64(black_box(&dirs), &mut cube_texels)?;
    // The inverse: the centres of the texels just found.
    let mut centres = vec![DVec3::ZERO; count];
    centres_isocube(&iso, black_box(&iso_texels), &mut centres);
    black_box(&centres);
    centres_cubemap(&cube, black_box(&cube_texels), &mut centres);
    black_box(&centres);
    iso.texel_centers_with(kernel, black_box(&iso_texels), &mut centres)?;
    black_box(&centres);
    Ok(())
}

#[inline(never)]
fn centres_isocube(iso: &isocube::Isocube, texels: &[u32], out: &mut [DVec3]) {
    for (o, &k) in out.iter_mut().zip(texels) {
        *o = iso.texel_center(iso.texel_at(k as usize));
    }
}

#[inline(never)]
fn centres_cubemap(cube: &cubemap::Cubemap, texels: &[u32], out: &mut [DVec3]) {
    for (o, &k) in out.iter_mut().zip(texels) {
        *o = cube.texel_center(cube.texel_at(k as usize));
    }
}
