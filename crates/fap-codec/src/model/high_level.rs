//! FAP1 (viseme) and FAP2 (expression): the two high-level FAPs and their tables.

/// The 15 MPEG-4 visemes: `(name, phonemes, example words)`, indexed by viseme number.
pub const VISEMES: [(&str, &str, &str); 15] = [
    ("sil", "none", ""),
    ("PP", "p b m", "put, bed, mill"),
    ("FF", "f v", "far, voice"),
    ("TH", "T D", "think, that"),
    ("DD", "t d", "tip, doll"),
    ("kk", "k g", "call, gas"),
    ("CH", "tS dZ S", "chair, join, she"),
    ("SS", "s z", "sir, zeal"),
    ("nn", "n l", "lot, not"),
    ("RR", "r", "red"),
    ("aa", "A:", "car"),
    ("E", "e", "bed"),
    ("ih", "I", "tip"),
    ("oh", "Q", "top"),
    ("ou", "U", "book"),
];

/// The 7 MPEG-4 expressions, indexed by expression number.
pub const EXPRESSIONS: [&str; 7] = ["neutral", "joy", "sadness", "anger", "fear", "disgust", "surprise"];

/// Largest viseme number.
pub const MAX_VISEME: u8 = 14;
/// Largest expression number.
pub const MAX_EXPRESSION: u8 = 6;
/// Largest viseme blend and expression intensity.
pub const MAX_INTENSITY: u8 = 63;

/// FAP1: a blend of two visemes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Viseme {
    /// First viseme, 0..=14.
    pub select1: u8,
    /// Second viseme, 0..=14.
    pub select2: u8,
    /// 0..=63: the weight of `select1` is `blend / 63`, that of `select2` is `1 - blend / 63`.
    pub blend: u8,
    /// This frame's low-level FAPs define the viseme.
    pub def: bool,
}

impl Viseme {
    /// The weights of the two visemes, `(w1, w2)`, summing to 1.
    pub fn weights(&self) -> (f32, f32) {
        let w = f32::from(self.blend) / 63.0;
        (w, 1.0 - w)
    }

    /// Whether every field is inside its coding range.
    pub fn is_valid(&self) -> bool {
        self.select1 <= MAX_VISEME && self.select2 <= MAX_VISEME && self.blend <= MAX_INTENSITY
    }
}

/// FAP2: two expressions, each with an intensity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Expression {
    /// First expression, 0..=6.
    pub select1: u8,
    /// Intensity of the first, 0..=63.
    pub intensity1: u8,
    /// Second expression, 0..=6.
    pub select2: u8,
    /// Intensity of the second, 0..=63.
    pub intensity2: u8,
    /// The expression may change the neutral face before FAP3..=68 apply.
    pub init_face: bool,
    /// This frame's low-level FAPs define the expression.
    pub def: bool,
}

impl Expression {
    /// The weights of the two expressions, `(i1 / 63, i2 / 63)`.
    pub fn weights(&self) -> (f32, f32) {
        (f32::from(self.intensity1) / 63.0, f32::from(self.intensity2) / 63.0)
    }

    /// Whether every field is inside its coding range.
    pub fn is_valid(&self) -> bool {
        self.select1 <= MAX_EXPRESSION
            && self.select2 <= MAX_EXPRESSION
            && self.intensity1 <= MAX_INTENSITY
            && self.intensity2 <= MAX_INTENSITY
    }
}
