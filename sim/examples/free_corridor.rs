//! How far is the dataset's truth, the planting lines' midline, from the centre of the *free*
//! corridor (midway between the crowns' footprints on the ground, the dataset's second truth:
//! `free_cols` of `line.json`, see `goji_sim::truth::free_centre_line`)? `free_corridor
//! DATASET_DIR` on a dataset written by `goji dataset`. The detector against both lines is
//! `goji eval DATASET_DIR` (`free_angle_err_deg`, `free_offset_err_px`, `calibration_free`).
use goji_sim::tools::eval::{median, point_line_errors};
use goji_sim::tools::images::{list_dataset, load_frame};

fn main() {
    let Some(dir) = std::env::args().nth(1) else {
        eprintln!("usage: free_corridor DATASET_DIR");
        std::process::exit(2);
    };
    let files = list_dataset(std::path::Path::new(&dir)).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1);
    });
    let (mut errs, mut without) = (Vec::new(), 0usize);
    for f in &files {
        let l = load_frame(f).unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(1);
        });
        let Some(t) = l.line.as_ref() else {
            without += 1;
            continue;
        };
        match t
            .free_line()
            .and_then(|free| point_line_errors(&t.points, &free, l.rgb.height))
        {
            Some(e) => errs.push(e),
            None => without += 1,
        }
    }
    if errs.is_empty() {
        println!("no frame has both lines ({without} without)");
        return;
    }
    let med = |k: usize| {
        median(
            errs.iter()
                .map(|e| if k == 0 { e.0 } else { e.1 })
                .collect(),
        )
    };
    let bad = errs.iter().filter(|e| e.0 > 5.0 || e.1 > 20.0).count();
    println!(
        "planting midline vs free corridor centre, {} frames ({without} without both lines): median {:.2} deg {:.1} px, {bad} beyond 5 deg or 20 px",
        errs.len(),
        med(0).unwrap_or(f64::NAN),
        med(1).unwrap_or(f64::NAN),
    );
}
