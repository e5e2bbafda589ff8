//! `bodykit train eval`: model and pose generalisation of a model on registrations (Sec 5.5.1).

use std::path::PathBuf;

use bodykit_train::evaluation::{self, EvalOptions};
use bodykit_train::outputs::EvalFiles;

use super::{finish, load_model, load_registrations, StageBars};

#[derive(clap::Args)]
pub struct Args {
    /// Model to evaluate (path or built-in name).
    model: String,
    /// Held-out registrations (folder of OBJ/PLY files or .npz, as for `train smpl`).
    #[arg(long)]
    registrations: PathBuf,
    /// JSON report; `<stem>.csv` and `<stem>.png` go beside it.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Numbers of shape coefficients to evaluate, ascending (default: 0 to all of them).
    #[arg(long, value_delimiter = ',')]
    components: Option<Vec<usize>>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let files = args.report.as_deref().map(EvalFiles::new);
    if let Some(files) = &files {
        files.check()?;
    }
    let model = load_model(&args.model)?;
    let regs = load_registrations(&args.registrations, &model)?;
    let opts = EvalOptions {
        components: args.components,
        ..EvalOptions::default()
    };
    let bars = StageBars::new()?;
    let progress = |stage: &str, done: usize, total: usize| bars.report(stage, done, total);
    let started = std::time::Instant::now();
    let report = finish(
        &bars,
        evaluation::evaluate(&model, &regs, &opts, &progress),
        "evaluating",
    )?;
    if let Some(files) = &files {
        files.write(&report)?;
    }
    println!("evaluated in {:.1} s", started.elapsed().as_secs_f64());
    print!("{}", report.csv());
    if let Some(f) = &files {
        println!(
            "wrote {}, {}, {}",
            f.json.display(),
            f.csv.display(),
            f.png.display()
        );
    }
    Ok(())
}
