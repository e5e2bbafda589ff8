//! OpenDR's "hello world" (thesis Fig 4-2 to 4-4): fits the SH-lit earth of
//! [`fit`] from a ≥ 20 % offset start (translation, then translation +
//! rotation + light) and writes the Fig 4-4 panels (observed, initial |difference|, final
//! |difference|, result) as PNG.
//!
//! `cargo run --release -p bodykit-dr --example hello_world -- [OUT_DIR] [--gpu]`; `cargo test
//! -p bodykit-dr` runs its reduced-size test.

mod earth;
mod fit;
#[cfg(test)]
mod tests;

use bodykit_dr::{CpuRasterizer, GpuRasterizer, Image, Rasterizer};
use fit::{EarthPose, HelloWorld};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = std::path::PathBuf::from(
        args.iter()
            .find(|a| !a.starts_with("--"))
            .map_or("hello_world_out", |s| s),
    );
    std::fs::create_dir_all(&out)?;
    let rasterizer: Box<dyn Rasterizer + Send + Sync> = if args.iter().any(|a| a == "--gpu") {
        Box::new(GpuRasterizer::new()?)
    } else {
        Box::new(CpuRasterizer::default())
    };
    let t0 = std::time::Instant::now();
    let o = HelloWorld::default().run(rasterizer)?;
    for (name, r) in [
        ("1 (translation)", &o.stage1),
        ("2 (translation + rotation + light)", &o.stage2),
    ] {
        println!(
            "stage {name}: energy {:.4} -> {:.4} in {} iterations ({:?})",
            r.initial_cost, r.final_cost, r.iterations, r.termination
        );
    }
    let (f, t) = (&o.fitted, &EarthPose::TRUTH);
    println!(
        "translation {:.3?} (truth {:?})",
        f.translation, t.translation
    );
    println!("rotation    {:.3?} (truth {:?})", f.rotation, t.rotation);
    println!("light       {:.3?}\n      truth {:?}", f.light, t.light);
    let mean = |img: &Image| img.data.iter().sum::<f64>() / img.data.len() as f64;
    println!(
        "mean |difference| {:.4} -> {:.4}; {:.1} s",
        mean(&o.panels.initial_difference),
        mean(&o.panels.final_difference),
        t0.elapsed().as_secs_f64()
    );
    o.panels.save(&out)?;
    println!(
        "wrote {}/{{observed,initial_difference,final_difference,result}}.png",
        out.display()
    );
    Ok(())
}
