//! Objects whose mass, friction and size nobody measured are drawn per world from a stated
//! spread (`property_spread`), on a random stream of their own.

use tendon_sim::world::World;

fn world(spread: &str, seed: u64) -> World {
    let text = format!(
        r#"World(name: "spread", table: (height: 0.75, size: (1.0, 1.0)),
      objects: [(name: "box", shape: Box(size: (0.1, 0.06, 0.2)), pose: (xyz: (0.6, 0.0, 0.0)),
                 mass: 0.5, com: (0.0, 0.0, 0.08), friction: 0.6, placement_noise: (xy: 0.02, yaw: 0.2){spread})])"#
    );
    World::from_str(&text, "spread.ron", seed).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn properties_are_drawn_within_their_spread_per_seed_and_leave_the_placement_alone() {
    let spread = ", property_spread: (mass: 0.25, friction: 0.2, size: 0.1)";
    let mut masses = Vec::new();
    for seed in 0..40 {
        let w = world(spread, seed);
        let o = &w.objects()[0];
        assert!(
            (o.spec.mass / 0.5 - 1.0).abs() <= 0.25 + 1e-12,
            "{}",
            o.spec.mass
        );
        assert!((o.spec.friction / 0.6 - 1.0).abs() <= 0.2 + 1e-12);
        let tendon_sim::objects::ShapeSpec::Box { size } = o.spec.shape else {
            panic!("{:?}", o.spec.shape)
        };
        let f = size.0 / 0.1;
        assert!((f - 1.0).abs() <= 0.1 + 1e-12);
        assert!((size.1 / 0.06 - f).abs() < 1e-12 && (size.2 / 0.2 - f).abs() < 1e-12);
        // The centre of mass scales with the shape (0.08 of a 0.1 half-height stays inside).
        assert!((o.spec.com.2 / 0.08 - f).abs() < 1e-12, "{:?}", o.spec.com);
        // The same seed draws the same object; the placement is the unspread world's.
        assert_eq!(w.objects()[0].spec, world(spread, seed).objects()[0].spec);
        let plain = world("", seed);
        let (a, b) = (o.pose.translation, plain.objects()[0].pose.translation);
        assert!((a.x - b.x).abs() < 1e-12 && (a.y - b.y).abs() < 1e-12);
        masses.push(o.spec.mass);
    }
    // They do vary: across 40 seeds the masses span most of ±25%.
    let (lo, hi) = masses
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, h), m| (l.min(*m), h.max(*m)));
    assert!(lo < 0.5 * 0.85 && hi > 0.5 * 1.15, "{lo}..{hi}");
    // A spread out of range is refused by name.
    let e = World::from_str(
        &r#"World(name: "s", table: (height: 0.75, size: (1.0, 1.0)),
      objects: [(name: "box", shape: Box(size: (0.1, 0.1, 0.1)), pose: (xyz: (0.6, 0.0, 0.0)),
                 mass: 0.5, property_spread: (mass: 1.5))])"#,
        "s.ron",
        1,
    )
    .err()
    .expect("refused");
    assert!(e.to_string().contains("property spread of the mass"), "{e}");
}

#[test]
fn the_reflectivity_is_drawn_within_its_spread_and_as_drawn_properties_says() {
    let spread = ", reflectivity: 1.8, property_spread: (reflectivity: 0.3)";
    let mut seen = Vec::new();
    for seed in 0..40 {
        let w = world(spread, seed);
        let r = w.objects()[0].spec.reflectivity;
        // Within ±30% of 1.8, held at the brightest a surface may be (2).
        assert!(
            (1.26 - 1e-12..=tendon_sim::objects::MAX_REFLECTIVITY).contains(&r),
            "{r}"
        );
        // What an experiment measuring the instance on its own rig draws.
        let specs = tendon_sim::world_file::parse_world(
            &format!(
                r#"World(name: "spread", table: (height: 0.75, size: (1.0, 1.0)),
      objects: [(name: "box", shape: Box(size: (0.1, 0.06, 0.2)), pose: (xyz: (0.6, 0.0, 0.0)),
                 mass: 0.5, com: (0.0, 0.0, 0.08), friction: 0.6, placement_noise: (xy: 0.02, yaw: 0.2){spread})])"#
            ),
            "spread.ron",
        )
        .unwrap()
        .objects;
        let drawn = tendon_sim::objects::drawn_properties(&specs, seed);
        assert_eq!(drawn[0], w.objects()[0].spec, "seed {seed}");
        seen.push(r);
    }
    let (lo, hi) = seen
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, h), m| (l.min(*m), h.max(*m)));
    assert!(lo < 1.8 * 0.8 && hi == 2.0, "{lo}..{hi}");
}
