//! Stones: procedural boulders on many seeds, and the real-18 scans.

use crate::real_stones;
use cairn_drivers::mesh::mass::MassMethod;
use cairn_drivers::mesh::repair::{RepairOptions, repair, topology};
use cairn_drivers::mesh::{self, Units};
use cairn_drivers::stone::procedural::{BoulderParams, boulder};
use cairn_drivers::stone::{GRANITE_DENSITY, Stone};

#[test]
fn procedural_masses_fall_in_the_paper_band_on_1000_seeds() {
    let p = BoulderParams::default();
    let mut masses = Vec::with_capacity(1000);
    for seed in 0..1000u64 {
        let s = boulder(format!("s{seed}").parse().unwrap(), seed, &p).unwrap();
        assert!((445.0..=2425.0).contains(&s.mass()), "seed {seed}: {} kg", s.mass());
        assert!(topology(s.mesh()).is_closed(), "seed {seed}");
        assert_eq!(s.mass_properties().method, MassMethod::Exact);
        let d = s.mass_properties().equivalent_diameter();
        assert!((0.68..=1.21).contains(&d), "seed {seed}: diameter {d}");
        masses.push(s.mass());
    }
    let mean = masses.iter().sum::<f64>() / masses.len() as f64;
    assert!((900.0..1150.0).contains(&mean), "mean {mean} kg");
    // Deterministic: the same seed gives the same stone, vertex for vertex.
    let again = boulder("s17".parse().unwrap(), 17, &p).unwrap();
    assert_eq!(again, boulder("s17".parse().unwrap(), 17, &p).unwrap());
}

#[test]
fn real_scans_load_repair_and_scale() {
    let files = real_stones();
    assert_eq!(files.len(), 16, "expected the 16 real-18 meshes");
    let mut open_before = 0;
    for f in &files {
        let raw = mesh::read(f).unwrap();
        let (fixed, report) = repair(&raw, &RepairOptions::default()).unwrap();
        open_before += usize::from(report.before.open_edges > 0);
        assert!(report.after.is_closed(), "{}: {report}", f.display());
        let units = Units::detect(fixed.longest_side());
        let name = f.file_name().unwrap().to_str().unwrap();
        // StonePacking-3D: 174–178 in metres, the rest in centimetres.
        let want =
            if ["174", "175", "176", "177", "178"].iter().any(|n| name.contains(n)) { Units::M } else { Units::Cm };
        assert_eq!(units, want, "{name}");
        let scale = 1.1 / fixed.longest_side();
        let (stone, _) = Stone::from_mesh("s".parse().unwrap(), fixed.scaled(scale), GRANITE_DENSITY).unwrap();
        assert_eq!(stone.mass_properties().method, MassMethod::Exact);
        assert!((200.0..3000.0).contains(&stone.mass()), "{name}: {} kg", stone.mass());
        // The repaired solid agrees with the raw one's convex hull from below.
        let hull = cairn_drivers::mesh::mass::mass_properties(&raw.scaled(scale)).unwrap();
        assert!(stone.volume() <= hull.volume * 1.0001, "{name}");
    }
    assert!(open_before >= 10, "the scans were expected to arrive open");
}
