//! `tendon experiment pretouch-grasping`: 000's grasping trials — the reactive pre-touch tree
//! (`trees/pretouch_grasp.ron`), the same with a blind close as its fallback
//! (`trees/pretouch_grasp_fallback.ron`), and an open-loop close (`trees/pretouch_open_loop.ron`)
//! on the household objects of `household-000` (or every object of `--world`, e.g.
//! `evaluation-000`'s objects kept for evaluation only), one object at a time ([`PLACE`]),
//! with its placement noise raised to `--noise-xy` / `--noise-yaw`, on the same seeds.
//!
//! Each trial is a run of the tree through a [`Session`] (what `tendon run` does), on a world
//! of the robot and that object, aimed at what a user would pass for the object's pose
//! (`target`, set as `--set` would): the palm facing down over the object's nominal centre
//! (the world draws the true one with the placement noise), high enough for the fingers'
//! inner links to clear the object's top as the user estimates it — its height plus a
//! Gaussian error of [`HEIGHT_NOISE`], drawn per trial from the seed, the same for every
//! controller ([`super::table1::palm_height`]). Every trial draws its object's
//! properties, reflectivity included ([`PROPERTY_SPREAD`]), and that instance's reflectivity
//! is measured on the rig as in Table I (the peak reading of a slow close,
//! [`super::table1::measure_reflectivity`]) and given to the reactive trees
//! (`reflectivity`). Every tree has the same budget: two attempts. With `--workers N` (default
//! 2, one per core) the trials are spread over child `tendon` processes, N at a time, each
//! running one object on up to ten seeds in-process, one session per controller;
//! `--workers 1` runs them all in this process. A progress bar shows on a terminal; each trial's report is written to
//! the work directory. A trial succeeds when the tree succeeds,
//! the ground truth shows the object lifted in the hand at the end, and the grasp holds it
//! through the sim's shake test — 000 "picks up the object and moves it to verify that the
//! grasp is stable" (the report's `outcomes.shake_stable`, run on a copy of the world). The
//! report also gives how far the grasp pushed the object and whether it was knocked over.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use tendon::session::{Options as RunOptions, Session};

use serde::{Deserialize, Serialize};
use tendon_sim::objects::{ObjectSpec, PlacementNoise, PropertySpread};
use tendon_sim::world_file::{WorldSpec, load_world};

/// The household objects the trials grasp (000 §V-C: Table I's six, the shiny can and the
/// transparent cup that return no light, and the ski boot too heavy to lift).
pub const OBJECTS: [&str; 9] = [
    "brown_wood_bowl",
    "beige_plastic_bowl",
    "black_plastic_box",
    "blue_plastic_box",
    "cardboard_box",
    "yellow_box",
    "shiny_can",
    "transparent_cup",
    "ski_boot",
];

/// The objects of `world` a hand can grasp, in the file's order (its fixtures left out):
/// what the experiment runs when no `--object` is given. For `household-000` these are
/// [`OBJECTS`].
pub fn graspable_objects(world: &Path) -> Result<Vec<String>, String> {
    let spec = load_world(world).map_err(|e| e.to_string())?;
    let names: Vec<String> = spec
        .objects
        .iter()
        .filter(|o| !o.fixed)
        .map(|o| o.name.clone())
        .collect();
    if names.is_empty() {
        return Err(format!("{} has no object to grasp", world.display()));
    }
    Ok(names)
}

/// The controllers compared: the pre-touch tree, the same with a blind close as its
/// fallback, and the open-loop close.
pub const REACTIVE: &str = "reactive";
pub const FALLBACK: &str = "reactive+fallback";
pub const OPEN_LOOP: &str = "open-loop";
/// The three, in the order the tables print them.
pub const CONTROLLERS: [&str; 3] = [REACTIVE, FALLBACK, OPEN_LOOP];

/// One trial.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Trial {
    pub object: String,
    pub seed: u64,
    pub controller: String,
    pub success: bool,
    pub tree_status: String,
    /// The object was in the hand, off the table, when the tree ended.
    pub lifted: bool,
    /// The shake test's verdict on a lifted object: `stable`, `slipped` (held, but moved in
    /// the hand), `dropped`, or why the test could not run; `None` when nothing was lifted.
    pub shake: Option<String>,
    /// Why a leaf failed, if one did.
    pub failures: Vec<String>,
    /// How far the object's centre of mass ended from where it was placed (m).
    pub displacement_m: Option<f64>,
    pub knocked_over: bool,
    /// In clutter, the neighbour was lifted too (the trial fails: the hand took both).
    #[serde(default)]
    pub neighbour_lifted: bool,
    /// The reflectivity measured on this trial's instance of the object (0: no return); the
    /// reactive trees are given it.
    #[serde(default)]
    pub reflectivity_measured: f64,
    pub sim_time_s: f64,
}

/// How far off a user's estimate of an object's height is (σ, m): a depth camera's at a
/// metre, as 000's set-up would have measured it.
pub const HEIGHT_NOISE: f64 = 0.01;

/// Totals per controller.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Totals {
    pub controller: String,
    pub trials: usize,
    /// Trials that ended with the object lifted (held through the shake or not).
    pub lifted: usize,
    pub successes: usize,
    pub success_rate: f64,
    /// The success rate's 95% Wilson interval.
    pub success_interval: (f64, f64),
    /// Successes and trials on Table I's six objects (those that return light and can be
    /// lifted).
    pub table1_successes: usize,
    pub table1_trials: usize,
    pub knocked_over: usize,
    /// Trials that lifted the neighbour too, in clutter.
    #[serde(default)]
    pub neighbour_lifted: usize,
    /// Mean displacement of the objects that were lifted (m).
    pub mean_displacement_m: f64,
    /// Its 95% interval (m).
    pub mean_displacement_interval_m: (f64, f64),
}

/// The whole experiment.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Grasping {
    pub world: PathBuf,
    pub noise_xy_m: f64,
    pub noise_yaw_rad: f64,
    /// σ of the error in the object heights the trees are given (m).
    pub height_noise_m: f64,
    pub seeds: Vec<u64>,
    /// In clutter: per object, the neighbour standing flush against it ([`neighbour_of`]).
    #[serde(default)]
    pub neighbours: Vec<(String, String)>,
    pub reflectivity: Vec<(String, f64)>,
    pub trials: Vec<Trial>,
    pub totals: Vec<Totals>,
    /// 000's own grasping result: 26 trials on 21 objects, 3 failures.
    pub paper: String,
}

/// The options of a run.
pub struct Options<'a> {
    pub world: &'a Path,
    pub calibration: &'a Path,
    pub reactive_tree: &'a Path,
    pub fallback_tree: &'a Path,
    pub open_loop_tree: &'a Path,
    pub seeds: u64,
    /// The first seed (the trials run seeds `first_seed..first_seed + seeds`).
    pub first_seed: u64,
    pub noise_xy: f64,
    pub noise_yaw: f64,
    pub objects: Vec<String>,
    pub work_dir: &'a Path,
    /// Processes to spread the trials over (1: all in this one).
    pub workers: usize,
    /// Seeds of one object a child process runs (see [`SEEDS_PER_CHILD`]).
    pub seeds_per_child: u64,
    /// Grasp in clutter: each object with its neighbour flush against it ([`neighbour_of`]).
    pub clutter: bool,
    /// How far each trial's reflectivity departs from the world file's (± fraction; the
    /// default, [`PROPERTY_SPREAD`]'s, is 0.3).
    pub reflectivity_spread: f64,
}

impl Options<'_> {
    /// What the names of this run's files in the work directory start with: the world and
    /// the placement noise, so that runs side by side (σ 2 and 4 cm) do not read each
    /// other's worlds. (Runs with other trees or calibrations need their own `--work-dir`.)
    fn tag(&self) -> String {
        let world = self.world.file_stem().unwrap_or_default().to_string_lossy();
        let clutter = if self.clutter { "-clutter" } else { "" };
        let spread = if self.reflectivity_spread == PROPERTY_SPREAD.reflectivity {
            String::new()
        } else {
            format!("-refl{}", self.reflectivity_spread)
        };
        format!(
            "{world}{clutter}{spread}-xy{}-yaw{}",
            self.noise_xy, self.noise_yaw
        )
    }

    /// What each trial's object properties are drawn from.
    fn spread(&self) -> PropertySpread {
        PropertySpread {
            reflectivity: self.reflectivity_spread,
            ..PROPERTY_SPREAD
        }
    }

    /// The seeds the trials run on.
    fn seed_range(&self) -> Result<std::ops::Range<u64>, String> {
        let end = self.first_seed.checked_add(self.seeds).ok_or_else(|| {
            format!(
                "--first-seed {} with --seeds {} runs past the largest seed",
                self.first_seed, self.seeds
            )
        })?;
        Ok(self.first_seed..end)
    }
}

/// Runs every object on every seed with both trees.
pub fn run(registry: &tendon::tree::Registry, o: &Options) -> Result<Grasping, String> {
    let seeds = o.seed_range()?;
    if !(0.0..0.9).contains(&o.reflectivity_spread) {
        return Err(format!(
            "--reflectivity-spread must be in [0, 0.9), got {}",
            o.reflectivity_spread
        ));
    }
    if o.workers > 1 && (o.objects.len() > 1 || seeds.end - seeds.start > o.seeds_per_child) {
        return run_in_children(o, seeds);
    }
    let spec = load_world(o.world).map_err(|e| e.to_string())?;
    std::fs::create_dir_all(o.work_dir).map_err(|e| format!("{}: {e}", o.work_dir.display()))?;
    let model = tendon_behaviors::leaves::pretouch::ProximityModel::load(o.calibration)?;
    let mut jobs = Vec::new();
    for name in &o.objects {
        let object = spec
            .objects
            .iter()
            .find(|x| &x.name == name)
            .ok_or_else(|| format!("{} has no object `{name}`", o.world.display()))?;
        // One file per process: the children running one object's other seeds write theirs
        // at the same time (a shared file was caught half-written by another child's reset).
        let world_path = o.work_dir.join(format!(
            "{}-{name}-seeds{}-{}-world.ron",
            o.tag(),
            seeds.start,
            seeds.end - 1
        ));
        let neighbour = if o.clutter {
            Some(neighbour_of(&spec, name)?)
        } else {
            None
        };
        let world = world_of(
            &spec,
            object,
            neighbour,
            o.spread(),
            (o.noise_xy, o.noise_yaw),
        )?;
        std::fs::write(&world_path, world).map_err(|e| format!("{}: {e}", world_path.display()))?;
        let measured = seeds
            .clone()
            .map(|seed| measured_reflectivity(&spec, object, o.spread(), seed, &model.reference))
            .collect::<Result<Vec<f64>, String>>()?;
        let z = super::table1::palm_height(object, spec.table.height);
        for (controller, tree) in [
            (REACTIVE, o.reactive_tree),
            (FALLBACK, o.fallback_tree),
            (OPEN_LOOP, o.open_loop_tree),
        ] {
            let mut options = RunOptions::new(tree);
            options.world = Some(world_path.clone());
            options.time_limit_s = 120.0;
            jobs.push(Job {
                object: name.clone(),
                controller,
                neighbour: neighbour.map(|n| n.name.clone()),
                options,
                measured: measured.clone(),
                palm_height: z,
            });
        }
    }
    let trials = run_jobs(registry, &jobs, seeds.clone(), o.work_dir, &o.tag())?;
    Ok(assemble(o, &spec, seeds, trials))
}

/// The reflectivity of `object`'s instance on `seed` relative to the calibration surface
/// (`reference`), measured on the rig by the same simulated hand (0: no return): its
/// properties drawn as the trial's world draws them (from `spread`, the object first),
/// then measured as 000 §III-A measured a new object ([`super::table1::measure_reflectivity`]).
fn measured_reflectivity(
    spec: &WorldSpec,
    object: &ObjectSpec,
    spread: PropertySpread,
    seed: u64,
    reference: &tendon_behaviors::pretouch::Reflectivity,
) -> Result<f64, String> {
    let mut spread_object = object.clone();
    spread_object.property_spread = spread;
    let mut instance = tendon_sim::objects::drawn_properties(&[spread_object], seed).remove(0);
    instance.property_spread = PropertySpread::default();
    Ok(super::table1::measure_reflectivity(spec, &instance, seed)
        .map_err(|e| format!("measuring the reflectivity of `{}`: {e}", object.name))?
        .map_or(0.0, |r| r.relative_to(reference)))
}

/// The experiment's result from its trials: ordered as the table prints them (object, seed,
/// controller), with the totals.
fn assemble(
    o: &Options,
    spec: &WorldSpec,
    seeds: std::ops::Range<u64>,
    mut trials: Vec<Trial>,
) -> Grasping {
    // In clutter, each object's neighbour, as the trials' worlds placed it.
    let neighbours = o
        .objects
        .iter()
        .filter(|_| o.clutter)
        .filter_map(|name| {
            let n = neighbour_of(spec, name).ok()?;
            Some((name.clone(), n.name.clone()))
        })
        .collect();
    let order = |t: &Trial| {
        let c = CONTROLLERS.iter().position(|c| *c == t.controller);
        let obj = o.objects.iter().position(|n| *n == t.object);
        (obj, t.seed, c)
    };
    trials.sort_by_key(order);
    let totals = CONTROLLERS.iter().map(|c| totals_of(&trials, c)).collect();
    // Per object, the mean of its instances' measurements (one per seed).
    let reflectivity = o
        .objects
        .iter()
        .filter_map(|name| {
            let of: Vec<f64> = trials
                .iter()
                .filter(|t| &t.object == name && t.controller == REACTIVE)
                .map(|t| t.reflectivity_measured)
                .collect();
            (!of.is_empty()).then(|| (name.clone(), of.iter().sum::<f64>() / of.len() as f64))
        })
        .collect();
    Grasping {
        world: o.world.to_path_buf(),
        noise_xy_m: o.noise_xy,
        noise_yaw_rad: o.noise_yaw,
        height_noise_m: HEIGHT_NOISE,
        seeds: seeds.collect(),
        neighbours,
        reflectivity,
        trials,
        totals,
        paper: "000 §V-C: 26 grasps of 21 objects, 23 succeeded (failures: a shiny can and a \
                transparent cup with no optical return, a ski boot too heavy to lift)"
            .into(),
    }
}

/// Seeds of one object a child process runs, by default: small enough that the children,
/// `o.workers` at a time, end close together (whole objects left one worker running the last
/// object alone for minutes).
pub const SEEDS_PER_CHILD: u64 = 10;

/// Runs the trials in child `tendon experiment pretouch-grasping --workers 1 --object O`
/// processes, each on one object and up to `o.seeds_per_child` seeds, `o.workers` at a time,
/// and merges what they write: one process per object because a plugin's simulated world is
/// one per process. Each trial's object instance is measured on its own seed, so the split
/// changes no result.
fn run_in_children(o: &Options, seeds: std::ops::Range<u64>) -> Result<Grasping, String> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    std::fs::create_dir_all(o.work_dir).map_err(|e| format!("{}: {e}", o.work_dir.display()))?;
    let exe = std::env::current_exe().map_err(|e| format!("cannot find tendon itself: {e}"))?;
    let parts: Vec<(&String, std::ops::Range<u64>)> = o
        .objects
        .iter()
        .flat_map(|name| {
            let per = o.seeds_per_child.max(1);
            seeds
                .clone()
                .step_by(usize::try_from(per).unwrap_or(usize::MAX))
                .map(move |a| (name, a..a.saturating_add(per).min(seeds.end)))
        })
        .collect();
    let bar = progress_bar(parts.len() as u64);
    bar.set_message("parts");
    let next = AtomicUsize::new(0);
    let child = |name: &str, part: &std::ops::Range<u64>| -> Result<Grasping, String> {
        let json = o.work_dir.join(format!(
            "{}-{name}-seeds{}-{}.json",
            o.tag(),
            part.start,
            part.end
        ));
        let out = std::process::Command::new(&exe)
            .args([
                "experiment",
                "pretouch-grasping",
                "--workers",
                "1",
                "--object",
                name,
            ])
            .arg("--world")
            .arg(o.world)
            .arg("--calibration")
            .arg(o.calibration)
            .arg("--reactive")
            .arg(o.reactive_tree)
            .arg("--fallback")
            .arg(o.fallback_tree)
            .arg("--open-loop")
            .arg(o.open_loop_tree)
            .args(["--first-seed", &part.start.to_string()])
            .args(["--seeds", &(part.end - part.start).to_string()])
            .args(["--noise-xy", &o.noise_xy.to_string()])
            .args(["--noise-yaw", &o.noise_yaw.to_string()])
            .args(o.clutter.then_some("--clutter"))
            .args(["--reflectivity-spread", &o.reflectivity_spread.to_string()])
            .arg("--work-dir")
            .arg(o.work_dir)
            .arg("--json")
            .arg(&json)
            .env("CI", "1")
            .stdout(std::process::Stdio::null())
            .output()
            .map_err(|e| format!("cannot start the trials on {name}: {e}"))?;
        if !out.status.success() {
            let stderr = String::from_utf8_lossy(&out.stderr);
            return Err(stderr.trim().trim_start_matches("error: ").to_string());
        }
        let text =
            std::fs::read_to_string(&json).map_err(|e| format!("{}: {e}", json.display()))?;
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", json.display()))
    };
    let results: Vec<Result<Vec<Grasping>, String>> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..o.workers.min(parts.len()))
            .map(|_| {
                scope.spawn(|| {
                    let mut done = Vec::new();
                    while let Some((name, part)) = parts.get(next.fetch_add(1, Ordering::Relaxed)) {
                        done.push(child(name, part)?);
                        bar.inc(1);
                    }
                    Ok(done)
                })
            })
            .collect();
        workers
            .into_iter()
            .map(|w| {
                w.join()
                    .unwrap_or_else(|_| Err("a trial worker panicked".into()))
            })
            .collect()
    });
    bar.finish_and_clear();
    let mut trials = Vec::new();
    for r in results {
        for g in r? {
            trials.extend(g.trials);
        }
    }
    let spec = load_world(o.world).map_err(|e| e.to_string())?;
    Ok(assemble(o, &spec, seeds, trials))
}

/// One tree on one object's world, run on every seed in one session.
struct Job {
    object: String,
    controller: &'static str,
    /// In clutter, the object standing flush against it.
    neighbour: Option<String>,
    options: RunOptions,
    /// Per seed (from the first), the reflectivity measured on the object's instance.
    measured: Vec<f64>,
    /// The palm height over the object's true top [m]; each trial's target misses it by the
    /// user's height error.
    palm_height: f64,
}

impl Job {
    /// The target a user would pass on `seed`: the palm over the nominal centre, at the
    /// height of the object's top as estimated with [`HEIGHT_NOISE`] (the same draw for every
    /// controller of an object and seed).
    fn target(&self, seed: u64) -> String {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let z = self.palm_height + tendon_sim::sensors::noise::gaussian(&mut rng, HEIGHT_NOISE);
        let (x, y) = PLACE;
        format!("Pose(frame: \"world\", xyz: ({x}, {y}, {z}), rpy: (3.141592653589793, 0.0, 0.0))")
    }
}

/// Runs the jobs one after another in this process, each trial's report written to
/// `work_dir`, with a progress bar on a terminal (quiet in CI and pipes). (A plugin's state,
/// the simulated world, is one per process, so one session at a time: [`run`] spreads
/// objects over processes instead.)
fn run_jobs(
    registry: &tendon::tree::Registry,
    jobs: &[Job],
    seeds: std::ops::Range<u64>,
    work_dir: &Path,
    tag: &str,
) -> Result<Vec<Trial>, String> {
    let bar = progress_bar((jobs.len() * seeds.clone().count()) as u64);
    let mut trials = Vec::new();
    for job in jobs {
        bar.set_message(format!("{} on {}", job.controller, job.object));
        trials.extend(run_job(registry, job, seeds.clone(), work_dir, tag, &bar)?);
    }
    bar.finish_and_clear();
    Ok(trials)
}

/// A progress bar of `total` steps on a terminal; hidden in CI and pipes.
fn progress_bar(total: u64) -> ProgressBar {
    let target = match std::io::stderr().is_terminal() && std::env::var_os("CI").is_none() {
        true => ProgressDrawTarget::stderr(),
        false => ProgressDrawTarget::hidden(),
    };
    let bar = ProgressBar::with_draw_target(Some(total), target);
    if let Ok(style) =
        ProgressStyle::with_template("{bar:40} {pos}/{len} {elapsed} ({eta} left) {msg}")
    {
        bar.set_style(style);
    }
    bar
}

/// One job's trials, one session for every seed.
fn run_job(
    registry: &tendon::tree::Registry,
    job: &Job,
    seeds: std::ops::Range<u64>,
    work_dir: &Path,
    tag: &str,
    bar: &ProgressBar,
) -> Result<Vec<Trial>, String> {
    let describe =
        |e: &dyn std::fmt::Display| format!("{} trials on {}: {e}", job.controller, job.object);
    let mut session =
        Session::open(registry.clone(), job.options.clone()).map_err(|e| describe(&e))?;
    let mut trials = Vec::new();
    for (k, seed) in seeds.enumerate() {
        let mut sets = vec![("target".to_string(), job.target(seed))];
        let measured = job.measured[k];
        if job.controller != OPEN_LOOP {
            // No return at all (the shiny can, the cup): the tree gets the calibration
            // surface's brightness, and must fail on its own evidence.
            let given = if measured > 0.0 { measured } else { 1.0 };
            sets.push(("reflectivity".into(), given.to_string()));
        }
        session.set_overrides(sets);
        let trial = match session.run(seed, None) {
            Ok(t) => t,
            Err(e) => {
                session.close();
                return Err(describe(&e));
            }
        };
        let report = work_dir.join(format!(
            "{tag}-{}-{seed}-{}.json",
            job.object, job.controller
        ));
        let text = serde_json::to_string_pretty(&trial).map_err(|e| e.to_string())?;
        std::fs::write(&report, text).map_err(|e| format!("{}: {e}", report.display()))?;
        trials.push(trial_of(&trial, job, seed, measured));
        bar.inc(1);
    }
    session.close();
    Ok(trials)
}

/// Where the object of a trial stands (world x, y): in reach of the WAM with the palm
/// facing down.
pub const PLACE: (f64, f64) = (0.7, 0.15);

/// How far each trial's object departs from its world-file mass, friction, size and
/// reflectivity (uniform, ± these fractions): 000 gives none of them, so no controller may
/// rely on the values the world file happens to hold. Stated assumptions: ±25% mass, ±20%
/// friction, ±5% size (the user's height estimate stays the nominal one, plus
/// [`HEIGHT_NOISE`]), ±30% reflectivity (each trial's instance is measured on the rig).
pub const PROPERTY_SPREAD: PropertySpread = PropertySpread {
    mass: 0.25,
    friction: 0.2,
    size: 0.05,
    reflectivity: 0.3,
};

/// The world of one object's trials: the robot and that object at [`PLACE`], with its
/// placement noise set to `noise` (xy, yaw) and its properties drawn from `spread`, as RON. One object at a
/// time, as 000 grasped them (the open BH8 spans 37 cm, wider than the gaps between
/// `household-000`'s objects), or in clutter with `neighbour` flush against its +y side
/// ([`neighbour_of`]).
fn world_of(
    spec: &WorldSpec,
    object: &ObjectSpec,
    neighbour: Option<&ObjectSpec>,
    spread: PropertySpread,
    (xy, yaw): (f64, f64),
) -> Result<String, String> {
    let mut w = spec.clone();
    let mut o = object.clone();
    o.pose.xyz = (PLACE.0, PLACE.1, o.pose.xyz.2);
    o.placement_noise = PlacementNoise { xy, yaw };
    o.property_spread = spread;
    w.name = format!("{}-{}", spec.name, object.name);
    w.objects = vec![o];
    if let Some(n) = neighbour {
        let mut n = n.clone();
        // Given well clear on the +y side; the world slides it in until the two touch.
        n.pose.xyz = (PLACE.0, PLACE.1 + NEIGHBOUR_OFFSET, n.pose.xyz.2);
        n.placement_noise = PlacementNoise::default();
        n.property_spread = spread;
        n.flush_against = Some(object.name.clone());
        w.objects.push(n);
        w.name.push_str("-clutter");
    }
    w.agents.clear();
    ron::ser::to_string_pretty(&w, ron::ser::PrettyConfig::default().struct_names(true))
        .map_err(|e| e.to_string())
}

/// How far along +y a neighbour is given before the world slides it against its object [m]:
/// farther than any two shipped objects' half widths.
const NEIGHBOUR_OFFSET: f64 = 0.5;

/// The neighbour of `name` in clutter: the next graspable object of the world file after it
/// (the first after the last), whichever objects a run selects. It stands flush against the
/// object's +y side, the side the fingers do not close on (the BH8 closes F3 against F1 and
/// F2 along x), where F1 or F2, the spread or a placement error can still meet it and where
/// the proximity sensors see it, as on 000's table of objects "flush against each other".
pub fn neighbour_of<'a>(spec: &'a WorldSpec, name: &str) -> Result<&'a ObjectSpec, String> {
    let graspable: Vec<&ObjectSpec> = spec.objects.iter().filter(|o| !o.fixed).collect();
    let i = graspable
        .iter()
        .position(|o| o.name == name)
        .ok_or_else(|| format!("{} has no object `{name}` to grasp", spec.name))?;
    if graspable.len() < 2 {
        return Err(format!(
            "{} has no other object to stand beside `{name}`",
            spec.name
        ));
    }
    Ok(graspable[(i + 1) % graspable.len()])
}

fn trial_of(r: &tendon::session::Trial, job: &Job, seed: u64, measured: f64) -> Trial {
    let (name, controller) = (job.object.as_str(), job.controller);
    let status = r.status.as_str().to_string();
    let truth_of = |name: &str| {
        r.truth["objects"]
            .as_array()
            .and_then(|a| a.iter().find(|o| o["name"] == name))
    };
    let object = truth_of(name);
    let lifted = object.is_some_and(|o| o["lifted"].as_bool() == Some(true));
    let neighbour_lifted = job
        .neighbour
        .as_deref()
        .and_then(truth_of)
        .is_some_and(|o| o["lifted"].as_bool() == Some(true));
    let shake = r.truth["outcomes"]["objects"]
        .as_array()
        .and_then(|a| a.iter().find(|o| o["name"] == name))
        .filter(|_| lifted)
        .map(shake_verdict);
    let stable = shake.as_deref() == Some("stable");
    let displacement = object.and_then(|o| {
        let d = o["displacement"].as_array()?;
        let v: Vec<f64> = d.iter().filter_map(|x| x.as_f64()).collect();
        (v.len() == 3).then(|| (v[0] * v[0] + v[1] * v[1]).sqrt())
    });
    Trial {
        object: name.to_string(),
        seed,
        controller: controller.to_string(),
        success: r.status == tendon::tree::Status::Success && lifted && stable && !neighbour_lifted,
        tree_status: status,
        lifted,
        shake,
        failures: r
            .failures
            .iter()
            .map(|f| format!("{}: {}", f.node, f.reason))
            .collect(),
        displacement_m: displacement,
        knocked_over: object.is_some_and(|o| o["knocked_over"].as_bool() == Some(true)),
        neighbour_lifted,
        reflectivity_measured: measured,
        sim_time_s: r.sim_time_s,
    }
}

/// One object's shake outcome as a word (see [`Trial::shake`]).
fn shake_verdict(o: &serde_json::Value) -> String {
    if let Some(e) = o["shake_error"].as_str() {
        return format!("not run: {e}");
    }
    match (o["shake_stable"].as_bool(), o["shake_slipped"].as_bool()) {
        (Some(true), Some(true)) => "slipped".into(),
        (Some(true), _) => "stable".into(),
        (Some(false), _) => "dropped".into(),
        (None, _) => "not run".into(),
    }
}

fn totals_of(trials: &[Trial], controller: &str) -> Totals {
    let mine: Vec<&Trial> = trials
        .iter()
        .filter(|t| t.controller == controller)
        .collect();
    let successes = mine.iter().filter(|t| t.success).count();
    let table1: Vec<&&Trial> = mine
        .iter()
        .filter(|t| OBJECTS[..6].contains(&t.object.as_str()))
        .collect();
    let held: Vec<f64> = mine
        .iter()
        .filter(|t| t.success)
        .filter_map(|t| t.displacement_m)
        .collect();
    let pushed = super::mean_interval(&held);
    Totals {
        controller: controller.to_string(),
        trials: mine.len(),
        lifted: mine.iter().filter(|t| t.lifted).count(),
        successes,
        success_rate: successes as f64 / mine.len().max(1) as f64,
        success_interval: super::wilson(successes, mine.len()),
        table1_successes: table1.iter().filter(|t| t.success).count(),
        table1_trials: table1.len(),
        knocked_over: mine.iter().filter(|t| t.knocked_over).count(),
        neighbour_lifted: mine.iter().filter(|t| t.neighbour_lifted).count(),
        mean_displacement_m: pushed.0,
        mean_displacement_interval_m: pushed.1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../trees/worlds")
            .join(name)
    }

    #[test]
    fn the_default_objects_are_the_worlds_and_the_evaluation_objects_are_new() {
        assert_eq!(
            graspable_objects(&world("household-000.ron")).unwrap(),
            OBJECTS
        );
        let evaluation = graspable_objects(&world("evaluation-000.ron")).unwrap();
        assert!(evaluation.len() >= 6, "{evaluation:?}");
        assert!(evaluation.iter().all(|o| !OBJECTS.contains(&o.as_str())));
        // A world with only a fixture (the calibration card) has nothing to grasp.
        let e = graspable_objects(&world("calibration-000.ron")).unwrap_err();
        assert!(e.contains("no object to grasp"), "{e}");
    }

    #[test]
    fn an_objects_neighbour_is_the_worlds_next_graspable_object_round_to_the_first() {
        let spec = load_world(&world("household-000.ron")).unwrap();
        let next = |name: &str| neighbour_of(&spec, name).map(|o| o.name.clone());
        assert_eq!(next("brown_wood_bowl").unwrap(), "beige_plastic_bowl");
        assert_eq!(next("ski_boot").unwrap(), "brown_wood_bowl");
        let e = next("nothing").unwrap_err();
        assert!(e.contains("no object `nothing`"), "{e}");
        let mut lonely = spec.clone();
        lonely.objects.truncate(1);
        let e = neighbour_of(&lonely, "brown_wood_bowl").unwrap_err();
        assert!(e.contains("no other object"), "{e}");
    }
}
