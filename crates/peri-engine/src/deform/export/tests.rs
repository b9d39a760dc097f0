//! The basis as bytes: round trips (the synthetic face's basis, and bases made up at random),
//! `deform()` bit for bit after a round trip, cut and damaged bytes, hostile counts, and the
//! specification's worked example.

use fap_codec::{Expression, FapFrame, Viseme};
use glam::{Vec2, Vec3};

use super::super::{DeformationBasis, Jaw, Pupil, RegionMap, Rig, Tongue, lip_weights, translational};
use super::{BasisError, MAGIC};
use crate::model::synthetic::flat_face;

fn synthetic(cells: u32) -> (DeformationBasis, Vec<Vec3>) {
    let (model, rig) = flat_face(cells);
    (DeformationBasis::new(&model, &RegionMap::new(), &rig).unwrap(), model.mesh.positions)
}

/// Frames that exercise every stage: each FAP alone, everything at once, visemes and expressions.
fn frames() -> Vec<FapFrame> {
    let mut frames = Vec::new();
    for n in 3..=68u8 {
        let mut f = FapFrame::default();
        f.set(n, if matches!(n, 23..=26 | 47..=50) { 25_000 } else { 230 });
        frames.push(f);
    }
    let mut every = FapFrame::default();
    for n in 3..=68u8 {
        every.set(n, if matches!(n, 23..=26 | 47..=50) { -20_000 } else { -150 + i32::from(n) * 7 });
    }
    frames.push(every);
    let mut high = every;
    high.mask.set(1, true);
    high.mask.set(2, true);
    high.viseme = Viseme { select1: 10, select2: 14, blend: 21, def: false };
    high.expression = Expression { select1: 6, intensity1: 40, select2: 1, intensity2: 20, ..Expression::default() };
    frames.push(high);
    frames
}

fn bits(ps: &[Vec3]) -> Vec<[u32; 3]> {
    ps.iter().map(|p| p.to_array().map(f32::to_bits)).collect()
}

#[test]
fn the_synthetic_faces_basis_round_trips() {
    let (basis, _) = synthetic(20);
    let bytes = basis.to_bytes();
    assert_eq!(bytes[..4], MAGIC);
    let back = DeformationBasis::from_bytes(&bytes).unwrap();
    assert_eq!(back, basis);
    assert_eq!(back.to_bytes(), bytes);
    assert!(back.pupils.iter().all(Option::is_some) && back.tongue.is_some() && back.jaw.is_some());
}

#[test]
fn deform_after_a_round_trip_is_bit_identical() {
    let (model, rig) = flat_face(30);
    let rest = &model.mesh.positions;
    let listed_head = Rig { head: Some((Vec3::new(0.0, -8.0, -5.0), Some((0..400).collect()))), ..rig.clone() };
    for rig in [rig, listed_head, Rig::default()] {
        let basis = DeformationBasis::new(&model, &RegionMap::new(), &rig).unwrap();
        let back = DeformationBasis::from_bytes(&basis.to_bytes()).unwrap();
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for frame in frames() {
            basis.deform(rest, &frame, &mut a);
            back.deform(rest, &frame, &mut b);
            assert_eq!(bits(&a), bits(&b));
        }
    }
}

#[test]
fn rig_positions_the_model_lacks_are_left_out_so_the_bytes_read_back() {
    let (model, mut rig) = flat_face(6);
    let far = model.mesh.positions.len() as u32 + 5;
    rig.jaw.as_mut().unwrap().1.push(far);
    rig.pupils[1].push(far);
    rig.tongue.push(u32::MAX);
    let basis = DeformationBasis::new(&model, &RegionMap::new(), &rig).unwrap();
    assert!(!basis.jaw.as_ref().unwrap().positions.contains(&far));
    assert_eq!(DeformationBasis::from_bytes(&basis.to_bytes()).unwrap(), basis);
}

/// A small deterministic generator (64-bit LCG, top bits).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u32 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 33) as u32
    }
    fn below(&mut self, n: u32) -> u32 {
        self.next() % n.max(1)
    }
    fn number(&mut self) -> f32 {
        (self.next() as f32 / (1u32 << 31) as f32 - 0.5) * 20.0
    }
    fn vec3(&mut self) -> Vec3 {
        Vec3::new(self.number(), self.number(), self.number())
    }
    fn chance(&mut self) -> bool {
        self.next() & 1 == 1
    }
    fn indices(&mut self, positions: u32) -> Vec<u32> {
        (0..self.below(12)).map(|_| self.below(positions)).collect()
    }
}

fn made_up(rng: &mut Lcg) -> DeformationBasis {
    let positions = 1 + rng.below(500);
    let entries: Vec<Vec<(u32, Vec3)>> = (1..=68u8)
        .map(|n| {
            let count = if translational(n) && rng.chance() { rng.below(8) } else { 0 };
            (0..count).map(|_| (rng.below(positions), rng.vec3())).collect()
        })
        .collect();
    let jaw = rng.chance().then(|| Jaw {
        pivot: rng.vec3(),
        positions: rng.indices(positions),
        chin: rng.vec3(),
        mns: rng.number().abs(),
    });
    let head = match rng.below(3) {
        0 => None,
        1 => Some((rng.vec3(), None)),
        _ => Some((rng.vec3(), Some(rng.indices(positions)))),
    };
    let eyes = [(); 2].map(|_| rng.chance().then(|| (rng.vec3(), rng.indices(positions))));
    let pupils = [(); 2].map(|_| {
        rng.chance().then(|| {
            let radius = rng.number().abs();
            Pupil {
                positions: (0..rng.below(9))
                    .map(|_| (rng.below(positions), Vec2::new(rng.number(), rng.number())))
                    .collect(),
                radius,
                growth: rng.number().abs(),
                limit: radius + rng.number().abs(),
            }
        })
    });
    let tongue = rng.chance().then(|| Tongue {
        tip: rng.below(positions),
        body: rng.below(positions),
        left: rng.indices(positions),
        right: rng.indices(positions),
    });
    let lips = lip_weights(&entries);
    DeformationBasis { position_count: positions, entries, lips, jaw, head, eyes, pupils, tongue }
}

#[test]
fn made_up_bases_round_trip() {
    let mut rng = Lcg(0x5eed);
    for _ in 0..300 {
        let basis = made_up(&mut rng);
        let bytes = basis.to_bytes();
        let back = DeformationBasis::from_bytes(&bytes).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(back, basis);
        assert_eq!(back.to_bytes(), bytes);
    }
}

#[test]
fn every_cut_short_basis_is_an_error() {
    let (basis, _) = synthetic(3);
    let mut rng = Lcg(7);
    for bytes in [basis.to_bytes(), made_up(&mut rng).to_bytes(), made_up(&mut rng).to_bytes()] {
        for end in 0..bytes.len() {
            let err = DeformationBasis::from_bytes(&bytes[..end]).expect_err("a cut-short basis");
            assert!(!err.to_string().is_empty());
            let offset = match err {
                BasisError::Truncated { offset, .. } | BasisError::TooMany { offset, .. } => offset,
                other => panic!("cut at {end}: {other}"),
            };
            assert!(offset <= end, "cut at {end}: error at {offset}");
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert_eq!(
            DeformationBasis::from_bytes(&longer),
            Err(BasisError::TrailingBytes { offset: bytes.len(), count: 1 })
        );
    }
}

#[test]
fn damaged_bytes_give_an_error_or_a_basis_never_a_panic() {
    let (model, rig) = flat_face(3);
    let rest = &model.mesh.positions;
    let basis = DeformationBasis::new(&model, &RegionMap::new(), &rig).unwrap();
    let bytes = basis.to_bytes();
    let mut rng = Lcg(11);
    let mut out = Vec::new();
    let every = frames().pop().unwrap();
    for k in 0..4_000 {
        let mut damaged = bytes.clone();
        for _ in 0..1 + k % 4 {
            let at = rng.below(damaged.len() as u32) as usize;
            damaged[at] ^= 1 << rng.below(8);
        }
        // Whatever reads back deforms without a panic.
        if let Ok(b) = DeformationBasis::from_bytes(&damaged) {
            b.deform(rest, &every, &mut out);
        }
    }
}

/// The header, then FAP1's count.
fn header(positions: u32) -> Vec<u8> {
    let mut b = MAGIC.to_vec();
    b.extend_from_slice(&1u16.to_le_bytes());
    b.extend_from_slice(&0u16.to_le_bytes());
    b.extend_from_slice(&positions.to_le_bytes());
    b
}

/// A basis with no entries and no rig: the header, 68 zero counts, 7 zero flags.
fn empty(positions: u32) -> Vec<u8> {
    let mut b = header(positions);
    b.extend_from_slice(&[0; 68 * 4 + 7]);
    b
}

#[test]
fn hostile_and_wrong_fields_are_refused_where_they_are() {
    let invalid = |bytes: &[u8]| match DeformationBasis::from_bytes(bytes) {
        Err(BasisError::Invalid { offset, .. }) => offset,
        other => panic!("{other:?}"),
    };
    assert!(DeformationBasis::from_bytes(&empty(10)).is_ok());
    // A count of 2³² − 1 entries in a short file: refused before anything is allocated.
    let mut b = empty(10);
    b[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
    assert_eq!(
        DeformationBasis::from_bytes(&b),
        Err(BasisError::TooMany { offset: 12, expected: "a FAP's entries (16 bytes each)", count: u32::MAX, room: 17 })
    );
    let mut b = empty(10);
    b[0] = b'X';
    assert_eq!(invalid(&b), 0);
    let mut b = empty(10);
    b[4] = 2;
    assert_eq!(invalid(&b), 4);
    let mut b = empty(10);
    b[7] = 1;
    assert_eq!(invalid(&b), 6);
    // Entries for open_jaw (FAP3), which the basis does not blend.
    let mut b = header(10);
    b.extend_from_slice(&[0; 8]);
    b.extend_from_slice(&1u32.to_le_bytes());
    b.extend_from_slice(&[0; 16]);
    b.extend_from_slice(&[0; 65 * 4 + 7]);
    assert_eq!(invalid(&b), 20);
    // A position index past the position count, and a number that is not finite.
    let mut b = header(10);
    b.extend_from_slice(&[0; 12]);
    b.extend_from_slice(&1u32.to_le_bytes());
    b.extend_from_slice(&10u32.to_le_bytes());
    b.extend_from_slice(&[0; 12]);
    b.extend_from_slice(&[0; 64 * 4 + 7]);
    assert_eq!(invalid(&b), 28);
    b[28..32].copy_from_slice(&9u32.to_le_bytes());
    assert!(DeformationBasis::from_bytes(&b).is_ok());
    b[36..40].copy_from_slice(&f32::NAN.to_bits().to_le_bytes());
    assert_eq!(invalid(&b), 36);
    // A jaw flag of 2; a head kind of 3 (the flags follow the 68 counts, at 284).
    let mut b = empty(10);
    b[284] = 2;
    assert_eq!(invalid(&b), 284);
    let mut b = empty(10);
    b[285] = 3;
    assert_eq!(invalid(&b), 285);
    // A pupil whose widest radius is below its radius.
    let mut b = empty(10);
    b.truncate(288);
    b.push(1);
    for v in [0.1f32, 0.1, 0.4] {
        b.extend_from_slice(&v.to_bits().to_le_bytes());
    }
    b.extend_from_slice(&[0; 4 + 2]);
    assert!(DeformationBasis::from_bytes(&b).unwrap().pupils[0].is_some());
    b[297..301].copy_from_slice(&0.05f32.to_bits().to_le_bytes());
    assert_eq!(invalid(&b), 297);
    let err = DeformationBasis::from_bytes(&b).unwrap_err().to_string();
    assert!(err.starts_with("basis byte 297: expected a pupil's widest radius"), "{err}");
}

#[test]
fn the_worked_example_of_the_specification() {
    // docs/basis-format.md, "Worked example": three positions; lower_t_midlip (FAP4) moves
    // position 2 down by 2⁻¹⁰ per unit; no rig.
    let mut entries = vec![Vec::new(); 68];
    entries[3] = vec![(2u32, Vec3::new(0.0, -0.0009765625, 0.0))];
    let basis = DeformationBasis {
        position_count: 3,
        lips: lip_weights(&entries),
        entries,
        jaw: None,
        head: None,
        eyes: [None, None],
        pupils: [None, None],
        tongue: None,
    };
    let bytes = basis.to_bytes();
    assert_eq!(bytes.len(), 307);
    assert_eq!(bytes[..12], [0x46, 0x43, 0x44, 0x42, 0x01, 0x00, 0x00, 0x00, 0x03, 0x00, 0x00, 0x00]);
    assert_eq!(bytes[12..24], [0; 12]);
    assert_eq!(
        bytes[24..44],
        [
            0x01, 0x00, 0x00, 0x00, // FAP4: one entry
            0x02, 0x00, 0x00, 0x00, // position 2
            0x00, 0x00, 0x00, 0x00, // dx = 0
            0x00, 0x00, 0x80, 0xba, // dy = −2⁻¹⁰ (0xba800000)
            0x00, 0x00, 0x00, 0x00, // dz = 0
        ]
    );
    assert!(bytes[44..].iter().all(|&b| b == 0));
    assert_eq!(DeformationBasis::from_bytes(&bytes).unwrap(), basis);
    let rest = [Vec3::ZERO, Vec3::X, Vec3::new(0.0, 1.0, 0.0)];
    let mut frame = FapFrame::default();
    frame.set(4, 100);
    let mut out = Vec::new();
    basis.deform(&rest, &frame, &mut out);
    assert_eq!(out[2], Vec3::new(0.0, 0.90234375, 0.0));
    assert_eq!(out[..2], rest[..2]);
}
