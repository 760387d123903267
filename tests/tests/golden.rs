//! Golden vectors: fixed frames, weights and seeds give exact, pinned
//! detections. A change here is a change of the detector's output on every
//! platform: update the pins only on purpose, and say why in the commit.

use goji_core::rng::SplitMix64;
use goji_core::weights::Weights;
use goji_core::{DetectorConfig, FrameView, HEIGHT, WIDTH, Workspace};
use goji_tests::corridor_frame;

fn detect(data: &[u8], cfg: &DetectorConfig, seed: u64) -> String {
    let mut ws = Box::new(Workspace::new());
    let frame = FrameView::new(data, WIDTH, HEIGHT).unwrap();
    let d = ws
        .detect(
            &Weights::colour_rule(),
            &frame,
            cfg,
            &mut SplitMix64::new(seed),
            None,
        )
        .unwrap();
    d.to_string()
}

#[test]
fn straight_corridor_default() {
    let data = corridor_frame((180.0, 236.0), (60.0, 356.0), 1);
    assert_eq!(
        detect(&data, &DetectorConfig::DEFAULT, 42),
        GOLDEN_STRAIGHT_DEFAULT
    );
}

#[test]
fn leaning_corridor_paper() {
    let data = corridor_frame((235.0, 285.0), (60.0, 240.0), 2);
    assert_eq!(
        detect(&data, &DetectorConfig::PAPER, 7),
        GOLDEN_LEANING_PAPER
    );
}

/// The driving configuration (its far vertex from a quadratic edge fit in
/// 128-bit integers) on the leaning corridor: straight edges, so the four
/// points stay on one line. Bent edges on the board: the firmware's
/// `driving` runs.
#[test]
fn leaning_corridor_driving() {
    let data = corridor_frame((235.0, 285.0), (60.0, 240.0), 2);
    assert_eq!(
        detect(&data, &DetectorConfig::DRIVING, 7),
        GOLDEN_LEANING_DRIVING
    );
}

#[test]
fn flat_frame_has_no_line() {
    let data = vec![128u8; WIDTH * HEIGHT * 3];
    let s = detect(&data, &DetectorConfig::DEFAULT, 1);
    assert!(s.ends_with("no-line=flat-histogram"), "{s}");
}

const GOLDEN_STRAIGHT_DEFAULT: &str = "oct=11505,15117,17654,20227,22796,3826,6411,8955 line=13312,13312,13312,13312 fit=36398/36445 conf=254 gens=250 evals=10917 otsu=124/65118 plant=50099 soil=36427 ok";
const GOLDEN_LEANING_PAPER: &str = "oct=14058,17839,17463,15991,15634,6096,6472,11795 line=15949,14629,11232,10865 fit=22414/24870 conf=192 gens=250 evals=10897 otsu=101/65450 plant=62694 soil=23826 ok";
const GOLDEN_LEANING_DRIVING: &str = "oct=15011,18247,17288,16347,15375,3817,7568,11279 line=16633,14289,11944,9600 fit=23797/23848 conf=253 gens=250 evals=10955 otsu=127/65010 plant=62701 soil=23820 ok";
