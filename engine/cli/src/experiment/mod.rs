//! `tendon experiment`: the source documents' experiments, rerun in the simulated world, with
//! our numbers printed beside the paper's (`--json FILE` writes them).

pub mod classify;
pub mod classify_gains;
pub mod grasping;
pub mod t42_rig;
pub mod table1;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Subcommand;

#[derive(Subcommand)]
pub enum Experiment {
    /// 000 Table I: pose estimation error of EstimatePose's filter on six objects at 0/10/20°.
    PretouchTable1 {
        /// World with the objects (by name) and the WAM + BH8.
        #[arg(long, default_value = "trees/worlds/household-000.ron")]
        world: PathBuf,
        /// Only these objects (repeatable; default: Table I's six if the world has them, e.g.
        /// household-000, else every object of the world, e.g. evaluation-000's).
        #[arg(long = "object")]
        objects: Vec<String>,
        /// Calibration set of the fingertip sensors.
        #[arg(long, default_value = "trees/calibration/sim_bh8_proximity.ron")]
        calibration: PathBuf,
        /// Trials per object and orientation (one per seed, from --first-seed).
        #[arg(long, default_value_t = 30)]
        seeds: u64,
        /// The first seed. The default runs held-out seeds (1000 up: the filter was tuned on
        /// 1–100).
        #[arg(long, default_value_t = 1000)]
        first_seed: u64,
        /// Serial number of the simulated hand that closes (its proximity sensors' gains and
        /// its dead tactile cells are drawn from it). The shipped calibration was recorded on serial 1; another serial is
        /// the sensor-mismatch experiment: one hand's calibration used on another hand.
        #[arg(long)]
        hand_serial: Option<u64>,
        /// Write the results as JSON.
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// 000 §V-C: grasp trials, the reactive pre-touch tree (alone, and with a blind close as
    /// its fallback) against an open-loop close.
    PretouchGrasping {
        #[arg(long, default_value = "trees/worlds/household-000.ron")]
        world: PathBuf,
        #[arg(long, default_value = "trees/calibration/sim_bh8_proximity.ron")]
        calibration: PathBuf,
        #[arg(long, default_value = "trees/pretouch_grasp.ron")]
        reactive: PathBuf,
        /// The reactive tree with a blind close as its fallback.
        #[arg(long, default_value = "trees/pretouch_grasp_fallback.ron")]
        fallback: PathBuf,
        #[arg(long, default_value = "trees/pretouch_open_loop.ron")]
        open_loop: PathBuf,
        /// How many seeds (placements) per object and controller, from --first-seed.
        #[arg(long, default_value_t = 30)]
        seeds: u64,
        /// The first seed. The default runs held-out seeds (1000 up: no constant was tuned on
        /// them; tuning uses 1–100). `--first-seed 8 --seeds 1 --object O` reruns one object's
        /// trials on seed 8.
        #[arg(long, default_value_t = 1000)]
        first_seed: u64,
        /// Standard deviation of each object's position on the table (m).
        #[arg(long, default_value_t = 0.02)]
        noise_xy: f64,
        /// Standard deviation of each object's yaw (rad).
        #[arg(long, default_value_t = 0.2)]
        noise_yaw: f64,
        /// Only these objects (repeatable; default: all nine).
        #[arg(long = "object")]
        objects: Vec<String>,
        /// Grasping in clutter: each object stands with a neighbour (the world's next object)
        /// flush against its side, as some of 000's objects stood.
        #[arg(long)]
        clutter: bool,
        /// How far each trial's object reflectivity departs from the world file's (uniform,
        /// ± this fraction; each instance is measured on the rig for the reactive trees).
        #[arg(long, default_value_t = grasping::PROPERTY_SPREAD.reflectivity)]
        reflectivity_spread: f64,
        /// Where the trials' worlds and reports go.
        #[arg(long, default_value = "target/experiments/pretouch-grasping")]
        work_dir: PathBuf,
        /// Child processes running at a time, each one object on up to ten seeds (one per
        /// core: a lock-step trial keeps its core busy; 1 runs every trial in this process).
        #[arg(long, default_value_t = 2)]
        workers: usize,
        /// Seeds of one object each child process runs.
        #[arg(long, hide = true, default_value_t = grasping::SEEDS_PER_CHILD)]
        seeds_per_child: u64,
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// 002 Table 4: single-grasp classification accuracy (random forest, 100 trees,
    /// 10-fold cross-validation) on model sets 1 and 2 and on the everyday objects in
    /// constrained and free orientations.
    ClassifyTable4(ClassifyRun),
    /// 002 Table 5: LDA, naive Bayes, a neural network, an SVM and random forests of 10 and
    /// 100 trees on the same folds (everyday objects, constrained orientations).
    ClassifyTable5(ClassifyRun),
    /// 002 Table 6: accuracy with 16, 8, 6 and 4 cells, kept by out-of-bag permutation
    /// importance (everyday objects, free orientations).
    ClassifySensors(ClassifyRun),
    /// 002 §5.3.1: the kinematics estimator's gains fitted on the simulated T42 as 002
    /// fitted theirs (an empty grasp, a rigid 70 mm cylinder), printed beside 002's, and the
    /// estimator checked on model-set-1 grasps placed by held-out seeds.
    ClassifyGains {
        /// Check grasps (one per seed, from --first-seed).
        #[arg(long, default_value_t = 60)]
        seeds: u64,
        /// The first seed of the check (held out: 1000 up).
        #[arg(long, default_value_t = 1000)]
        first_seed: u64,
        #[arg(long)]
        json: Option<PathBuf>,
    },
}

/// The settings 002's classification tables share.
#[derive(clap::Args)]
pub struct ClassifyRun {
    /// Grasps per object (002: 20), one seed each.
    #[arg(long, default_value_t = 20)]
    grasps: usize,
    /// The first seed (held out: 1000 up).
    #[arg(long, default_value_t = 1000)]
    first_seed: u64,
    #[arg(long)]
    json: Option<PathBuf>,
}

/// Prints a finished experiment with `print` and writes it to `json` if asked.
fn report<T: serde::Serialize>(
    json: &Option<PathBuf>,
    result: Result<T, String>,
    print: fn(&T),
) -> Result<(), String> {
    result.and_then(|t| {
        print(&t);
        write_json(json, &t)
    })
}

/// The 95% Wilson score interval of `successes` out of `n` trials (0..1); (0, 1) for none.
pub fn wilson(successes: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n) = (successes as f64, n as f64);
    let z: f64 = 1.959_963_984_540_054;
    let p = k / n;
    let centre = (p + z * z / (2.0 * n)) / (1.0 + z * z / n);
    let half = z / (1.0 + z * z / n) * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// The mean of `values` and its 95% interval (normal approximation: mean ± 1.96 s/√n, held
/// at 0 below: the values are magnitudes); (0, (0, 0)) for none.
pub fn mean_interval(values: &[f64]) -> (f64, (f64, f64)) {
    if values.is_empty() {
        return (0.0, (0.0, 0.0));
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    let half = 1.96 * (var / n).sqrt();
    (mean, ((mean - half).max(0.0), mean + half))
}

/// The mean of `values` and its 95% interval (held at 0 below), where values of one
/// cluster (the orientations of one placement) need not be independent — an object
/// symmetric about the vertical gives the same close at every orientation — so the interval
/// counts clusters, not values: the cluster-robust standard error of the mean,
/// `Σ_c (Σ_{i∈c} (x_i − x̄))² / n² · C/(C − 1)`, which is s/√n when every value is its own
/// cluster and the interval of the cluster means when a cluster's values are equal.
pub fn clustered_mean_interval<K: PartialEq>(values: &[(K, f64)]) -> (f64, (f64, f64)) {
    if values.is_empty() {
        return (0.0, (0.0, 0.0));
    }
    let n = values.len() as f64;
    let mean = values.iter().map(|(_, v)| v).sum::<f64>() / n;
    let mut sums: Vec<(&K, f64)> = Vec::new();
    for (key, v) in values {
        match sums.iter_mut().find(|(k, _)| *k == key) {
            Some((_, sum)) => *sum += v - mean,
            None => sums.push((key, v - mean)),
        }
    }
    let c = sums.len() as f64;
    let var = sums.iter().map(|(_, s)| s * s).sum::<f64>() / (n * n) * c / (c - 1.0).max(1.0);
    let half = 1.96 * var.sqrt();
    (mean, ((mean - half).max(0.0), mean + half))
}

fn write_json(path: &Option<PathBuf>, value: &impl serde::Serialize) -> Result<(), String> {
    if let Some(p) = path {
        let text = serde_json::to_string_pretty(value).map_err(|e| e.to_string())?;
        std::fs::write(p, text).map_err(|e| format!("cannot write {}: {e}", p.display()))?;
    }
    Ok(())
}

/// Runs one experiment and prints its table.
pub fn run(registry: &tendon::tree::Registry, e: Experiment) -> ExitCode {
    let result = match e {
        Experiment::PretouchTable1 {
            world,
            calibration,
            seeds,
            first_seed,
            hand_serial,
            objects,
            json,
        } => first_seed
            .checked_add(seeds.max(1))
            .ok_or_else(|| {
                format!("--first-seed {first_seed} with --seeds {seeds} runs past the largest seed")
            })
            .and_then(|end| {
                let objects = if objects.is_empty() {
                    table1::default_objects(&world)?
                } else {
                    objects
                };
                table1::run(&world, &calibration, first_seed..end, hand_serial, &objects)
            })
            .and_then(|t| {
                print_table1(&t);
                write_json(&json, &t)
            }),
        Experiment::PretouchGrasping {
            world,
            calibration,
            reactive,
            fallback,
            open_loop,
            seeds,
            first_seed,
            noise_xy,
            noise_yaw,
            objects,
            clutter,
            reflectivity_spread,
            work_dir,
            workers,
            seeds_per_child,
            json,
        } => {
            let objects = if objects.is_empty() {
                match grasping::graspable_objects(&world) {
                    Ok(o) => o,
                    Err(e) => {
                        eprintln!("error: {e}");
                        return ExitCode::FAILURE;
                    }
                }
            } else {
                objects
            };
            grasping::run(
                registry,
                &grasping::Options {
                    world: &world,
                    calibration: &calibration,
                    reactive_tree: &reactive,
                    fallback_tree: &fallback,
                    open_loop_tree: &open_loop,
                    seeds: seeds.max(1),
                    first_seed,
                    noise_xy,
                    noise_yaw,
                    objects,
                    work_dir: &work_dir,
                    workers: workers.max(1),
                    seeds_per_child,
                    clutter,
                    reflectivity_spread,
                },
            )
            .and_then(|g| {
                print_grasping(&g);
                write_json(&json, &g)
            })
        }
        Experiment::ClassifyTable4(r) => report(
            &r.json,
            classify::table4(Path::new("."), r.grasps.max(1), r.first_seed),
            classify::print_table4,
        ),
        Experiment::ClassifyTable5(r) => report(
            &r.json,
            classify::table5(Path::new("."), r.grasps.max(1), r.first_seed),
            classify::print_table5,
        ),
        Experiment::ClassifySensors(r) => report(
            &r.json,
            classify::table6(Path::new("."), r.grasps.max(1), r.first_seed),
            classify::print_table6,
        ),
        Experiment::ClassifyGains {
            seeds,
            first_seed,
            json,
        } => report(
            &json,
            first_seed
                .checked_add(seeds)
                .ok_or_else(|| {
                    format!(
                        "--first-seed {first_seed} with --seeds {seeds} runs past the largest seed"
                    )
                })
                .and_then(|end| classify_gains::run(first_seed..end)),
            classify_gains::print,
        ),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn print_table1(t: &table1::Table1) {
    println!(
        "000 Table I, simulated ({}; seeds {:?})",
        t.protocol, t.seeds
    );
    println!(
        "{:<20} {:>5} {:>6}  {:>8} {:>8} {:>8}",
        "object", "deg", "refl", "|d| cm", "|x| deg", "|z| deg"
    );
    for r in &t.trials {
        println!(
            "{:<20} {:>5.0} {:>6.2}  {:>8.2} {:>8.1} {:>8.1}",
            r.object,
            r.orientation_deg,
            r.reflectivity,
            r.abs_error[0],
            r.abs_error[1],
            r.abs_error[2]
        );
    }
    println!(
        "{:<33}  {:>8.2} {:>8.1} {:>8.1}",
        "mean |error|, tendon", t.mean_abs_error[0], t.mean_abs_error[1], t.mean_abs_error[2]
    );
    let [d, x, z] = t.mean_abs_error_interval;
    println!(
        "{:<33}  {:>8} {:>8} {:>8}",
        "  its 95% interval",
        format!("{:.2}–{:.2}", d.0, d.1),
        format!("{:.1}–{:.1}", x.0, x.1),
        format!("{:.1}–{:.1}", z.0, z.1)
    );
    println!(
        "{:<33}  {:>8.2} {:>8.1} {:>8.1}",
        "mean |error|, 000 Table I",
        t.paper_mean_abs_error[0],
        t.paper_mean_abs_error[1],
        t.paper_mean_abs_error[2]
    );
    // By object: where the mean comes from.
    let mut names: Vec<&str> = t.trials.iter().map(|r| r.object.as_str()).collect();
    names.dedup();
    for name in names {
        // Clustered by placement: its orientations may give one close (see
        // `clustered_mean_interval`).
        let of = |c: usize| -> Vec<(u64, f64)> {
            t.trials
                .iter()
                .filter(|r| r.object == name)
                .map(|r| (r.seed, r.abs_error[c]))
                .collect()
        };
        let closes = of(0).len();
        let [d, x, z] = [0, 1, 2].map(|c| clustered_mean_interval(&of(c)));
        println!(
            "  {name:<31}  {:>8.2} {:>8.1} {:>8.1}   (95%: {:.2}–{:.2} cm, {:.1}–{:.1}°, {:.1}–{:.1}°; {closes} closes)",
            d.0, x.0, z.0, d.1.0, d.1.1, x.1.0, x.1.1, z.1.0, z.1.1,
        );
    }
    if !t.unscored.is_empty() {
        let mut counts: Vec<(&str, usize)> = Vec::new();
        for u in &t.unscored {
            match counts.iter_mut().find(|(n, _)| *n == u.object) {
                Some((_, c)) => *c += 1,
                None => counts.push((&u.object, 1)),
            }
        }
        let list: Vec<String> = counts.iter().map(|(n, c)| format!("{n} {c}")).collect();
        println!(
            "not scored, not in the means (the finger never came within range): {} closes — {}",
            t.unscored.len(),
            list.join(", ")
        );
    }
}

fn print_grasping(g: &grasping::Grasping) {
    println!(
        "000 grasping trials, simulated: {} objects{}, seeds {:?}, placement noise {} m / {} rad",
        g.reflectivity.len(),
        if g.neighbours.is_empty() {
            ""
        } else {
            " in clutter (each with a neighbour flush against its +y side)"
        },
        g.seeds,
        g.noise_xy_m,
        g.noise_yaw_rad
    );
    println!(
        "{:<20} {:>4} {:<17} {:<8} {:<8} {:>9} {:>8}  failure",
        "object", "seed", "controller", "result", "shake", "pushed cm", "knocked"
    );
    for t in &g.trials {
        println!(
            "{:<20} {:>4} {:<17} {:<8} {:<8} {:>9} {:>8}  {}",
            t.object,
            t.seed,
            t.controller,
            match (t.success, t.lifted) {
                (true, _) => "success",
                (false, true) if t.neighbour_lifted => "both",
                (false, true) => "lifted",
                (false, false) => "failed",
            },
            t.shake
                .as_deref()
                .map_or("-", |v| if v.starts_with("not run") {
                    "not run"
                } else {
                    v
                }),
            t.displacement_m
                .map_or("-".to_string(), |d| format!("{:.1}", d * 100.0)),
            if t.knocked_over { "yes" } else { "no" },
            t.failures.first().map(String::as_str).unwrap_or("")
        );
    }
    let percent = |(lo, hi): (f64, f64)| format!("{:.0}–{:.0}%", 100.0 * lo, 100.0 * hi);
    println!(
        "{:<20} {:>6}  {}",
        "object",
        "refl.",
        grasping::CONTROLLERS.map(|c| format!("{c:<24}")).join(" ")
    );
    for (object, measured) in &g.reflectivity {
        let cells = grasping::CONTROLLERS.map(|c| {
            let (n, s) = g
                .trials
                .iter()
                .filter(|t| &t.object == object && t.controller == c)
                .fold((0, 0), |(n, s), t| (n + 1, s + usize::from(t.success)));
            format!("{:<24}", format!("{s}/{n} ({})", percent(wilson(s, n))))
        });
        println!("{object:<20} {measured:>6.3}  {}", cells.join(" "));
    }
    if !g.neighbours.is_empty() {
        let pairs: Vec<String> = g
            .neighbours
            .iter()
            .map(|(o, n)| format!("{n} beside {o}"))
            .collect();
        println!("neighbours (flush, +y side): {}", pairs.join(", "));
    }
    for s in &g.totals {
        let table1 = if s.table1_trials > 0 {
            format!(
                "; on Table I's six objects {}/{} ({})",
                s.table1_successes,
                s.table1_trials,
                percent(wilson(s.table1_successes, s.table1_trials))
            )
        } else {
            String::new()
        };
        println!(
            "{:<17} {}/{} held through the shake ({:.0}%, 95% CI {}){table1}; {} lifted{}, {} \
             knocked over, mean push of held objects {:.1} cm ({:.1}–{:.1})",
            s.controller,
            s.successes,
            s.trials,
            100.0 * s.success_rate,
            percent(s.success_interval),
            s.lifted,
            if g.neighbours.is_empty() {
                String::new()
            } else {
                format!(" ({} with the neighbour)", s.neighbour_lifted)
            },
            s.knocked_over,
            100.0 * s.mean_displacement_m,
            100.0 * s.mean_displacement_interval_m.0,
            100.0 * s.mean_displacement_interval_m.1
        );
    }
    println!(
        "paper: {} — 23/26 ({}); it reports no baseline",
        g.paper,
        percent(wilson(23, 26))
    );
    println!(
        "where ours differ: the paper's 26 grasps were one placement each of 21 objects; ours \
         are {} placements of each of {} simulated objects (σ {} m, {} rad, heights known to σ \
         {} m), its sensors met real surfaces where ours meet the simulator's model, and a \
         grasp here must also survive a 1.2 g shake",
        g.seeds.len(),
        g.reflectivity.len(),
        g.noise_xy_m,
        g.noise_yaw_rad,
        g.height_noise_m
    );
}

#[cfg(test)]
mod tests {
    use super::{clustered_mean_interval, mean_interval, wilson};

    #[test]
    fn a_clustered_interval_counts_placements_not_their_repeats() {
        let values = [0.3, 1.1, 0.7, 2.0, 0.2, 0.9];
        let alone: Vec<(usize, f64)> = values.iter().copied().enumerate().collect();
        assert_eq!(clustered_mean_interval(&alone), mean_interval(&values));
        // Each placement's close three times over (a symmetric object's three orientations):
        // the same mean, the interval of the six placements, not of eighteen closes.
        let repeated: Vec<(usize, f64)> = alone.iter().flat_map(|&p| [p, p, p]).collect();
        let (mean, (lo, hi)) = clustered_mean_interval(&repeated);
        let (mean1, (lo1, hi1)) = mean_interval(&values);
        assert!((mean - mean1).abs() < 1e-12);
        assert!(
            (lo - lo1).abs() < 1e-12 && (hi - hi1).abs() < 1e-12,
            "{lo}–{hi} vs {lo1}–{hi1}"
        );
        let naive = mean_interval(&repeated.iter().map(|p| p.1).collect::<Vec<_>>()).1;
        assert!(
            naive.1 - naive.0 < 0.7 * (hi - lo),
            "counting repeats narrows it: {naive:?}"
        );
    }

    #[test]
    fn wilson_intervals_match_the_published_values() {
        // Wilson (1927) score intervals at 95%: 5/10 → 23.7–76.3%, 0/10 → 0–27.8%,
        // 10/10 → 72.2–100%.
        let close = |(lo, hi): (f64, f64), (a, b): (f64, f64)| {
            (lo - a).abs() < 5e-4 && (hi - b).abs() < 5e-4
        };
        assert!(
            close(wilson(5, 10), (0.2366, 0.7634)),
            "{:?}",
            wilson(5, 10)
        );
        assert!(close(wilson(0, 10), (0.0, 0.2775)), "{:?}", wilson(0, 10));
        assert!(close(wilson(10, 10), (0.7225, 1.0)), "{:?}", wilson(10, 10));
        assert_eq!(wilson(0, 0), (0.0, 1.0));
    }
}
