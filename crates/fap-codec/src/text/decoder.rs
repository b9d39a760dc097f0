//! A push parser for `.fap` text: feed it chunks as they arrive, take frames out as lines complete.
//!
//! It keeps only the current, unfinished line, so feeding a file one byte at a time yields exactly
//! what feeding it whole yields (the fuzz target `text_chunking` checks this).

use std::collections::VecDeque;

use super::error::{TextError, TextErrorKind, quote};
use super::{Dialect, FapFile, FapHeader, LineEnding};
use crate::model::frame::{FapFrame, FapMask, FrameRate, MAX_FAP_VALUE};
use crate::model::high_level::{Expression, MAX_EXPRESSION, MAX_INTENSITY, MAX_VISEME, Viseme};

/// Limits and choices for the text parser.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseOptions {
    /// Force a dialect instead of detecting it from the first mask line.
    pub dialect: Option<Dialect>,
    /// The longest line accepted, in bytes (default 64 KiB).
    pub max_line_len: usize,
    /// The most frames accepted (default 10 million).
    pub max_frames: u64,
}

impl Default for ParseOptions {
    fn default() -> Self {
        ParseOptions { dialect: None, max_line_len: 64 * 1024, max_frames: 10_000_000 }
    }
}

#[derive(Clone, Debug)]
enum State {
    Header,
    Mask,
    Values { mask: FapMask, mask_line: u64 },
}

/// The push parser. See the module documentation.
#[derive(Debug)]
pub struct TextDecoder {
    options: ParseOptions,
    state: State,
    line: Vec<u8>,
    line_no: u64,
    header: Option<FapHeader>,
    dialect: Option<Dialect>,
    line_ending: Option<LineEnding>,
    ready: VecDeque<FapFrame>,
    last_number: Option<u32>,
    frames_seen: u64,
    rounded_values: u64,
    failed: Option<TextError>,
    finished: bool,
}

impl TextDecoder {
    /// A parser with the given options.
    pub fn new(options: ParseOptions) -> Self {
        TextDecoder {
            dialect: options.dialect,
            options,
            state: State::Header,
            line: Vec::new(),
            line_no: 0,
            header: None,
            line_ending: None,
            ready: VecDeque::new(),
            last_number: None,
            frames_seen: 0,
            rounded_values: 0,
            failed: None,
            finished: false,
        }
    }

    /// Feeds the next chunk of the file. After an error every call returns that error again.
    pub fn feed(&mut self, mut chunk: &[u8]) -> Result<(), TextError> {
        if let Some(e) = &self.failed {
            return Err(e.clone());
        }
        while !chunk.is_empty() {
            let (take, complete) = match chunk.iter().position(|&b| b == b'\n') {
                Some(i) => (i, true),
                None => (chunk.len(), false),
            };
            if self.line.len() + take > self.options.max_line_len {
                let e = TextError {
                    line: self.line_no + 1,
                    column: self.options.max_line_len as u64 + 1,
                    kind: TextErrorKind::LineTooLong { limit: self.options.max_line_len },
                };
                return Err(self.fail(e));
            }
            self.line.extend_from_slice(&chunk[..take]);
            chunk = &chunk[take..];
            if complete {
                chunk = &chunk[1..];
                self.end_line()?;
            }
        }
        Ok(())
    }

    /// Ends the input: parses a last line without a newline and checks that no frame is half-read.
    pub fn finish(&mut self) -> Result<(), TextError> {
        if let Some(e) = &self.failed {
            return Err(e.clone());
        }
        if self.finished {
            return Ok(());
        }
        if !self.line.is_empty() {
            self.end_line()?;
        }
        self.finished = true;
        let eof_line = self.line_no + 1;
        match self.state {
            State::Header => Err(self.fail(TextError::unexpected(
                eof_line,
                1,
                "a header line 'version name fps frame_count'",
                "end of file",
            ))),
            State::Values { mask_line, .. } => Err(self.fail(TextError::unexpected(
                eof_line,
                1,
                format!("the value line of the frame whose mask is on line {mask_line}"),
                "end of file",
            ))),
            State::Mask => Ok(()),
        }
    }

    /// The next complete frame, if one is ready.
    pub fn next_frame(&mut self) -> Option<FapFrame> {
        self.ready.pop_front()
    }

    /// The header, once its line has been read.
    pub fn header(&self) -> Option<&FapHeader> {
        self.header.as_ref()
    }

    /// The dialect: forced, or detected from the first mask line.
    pub fn dialect(&self) -> Option<Dialect> {
        self.dialect
    }

    /// The line ending of the first line.
    pub fn line_ending(&self) -> Option<LineEnding> {
        self.line_ending
    }

    /// How many non-integral values were rounded so far.
    pub fn rounded_values(&self) -> u64 {
        self.rounded_values
    }

    fn fail(&mut self, e: TextError) -> TextError {
        self.failed = Some(e.clone());
        e
    }

    fn end_line(&mut self) -> Result<(), TextError> {
        self.line_no += 1;
        let mut line = std::mem::take(&mut self.line);
        let crlf = line.last() == Some(&b'\r');
        if self.line_ending.is_none() {
            self.line_ending = Some(if crlf { LineEnding::CrLf } else { LineEnding::Lf });
        }
        let result = self.parse_line(&line);
        line.clear();
        self.line = line;
        result.map_err(|e| self.fail(e))
    }

    fn parse_line(&mut self, line: &[u8]) -> Result<(), TextError> {
        let first = line.iter().position(|b| !b.is_ascii_whitespace());
        match first {
            None => return Ok(()),
            Some(i) if line[i] == b'#' => return Ok(()),
            Some(_) => {}
        }
        let tokens = Tokens::new(line);
        match self.state.clone() {
            State::Header => self.parse_header(tokens),
            State::Mask => self.parse_mask(tokens),
            State::Values { mask, .. } => self.parse_values(tokens, mask),
        }
    }

    fn parse_header(&mut self, tokens: Tokens<'_>) -> Result<(), TextError> {
        let all: Vec<Token<'_>> = tokens.collect();
        let line = self.line_no;
        if all.len() < 3 {
            let col = all.last().map_or(1, |t| t.end_column());
            return Err(TextError::unexpected(
                line,
                col,
                "a header line 'version name fps frame_count'",
                format!("{} token(s)", all.len()),
            ));
        }
        let version = all[0];
        if std::str::from_utf8(version.text).ok().and_then(|s| s.parse::<f64>().ok()).is_none_or(|v| !v.is_finite()) {
            return Err(TextError::unexpected(
                line,
                version.column,
                "a version number such as 2.1",
                quote(version.text),
            ));
        }
        let fps_tok = all[all.len() - 2];
        let count_tok = all[all.len() - 1];
        let fps = std::str::from_utf8(fps_tok.text).ok().and_then(FrameRate::parse).ok_or_else(|| {
            TextError::unexpected(line, fps_tok.column, "a frame rate above 0 such as 25 or 12.5", quote(fps_tok.text))
        })?;
        let declared = parse_unsigned(count_tok.text).ok_or_else(|| {
            TextError::unexpected(line, count_tok.column, "a frame count (a whole number)", quote(count_tok.text))
        })?;
        let name = all[1..all.len() - 2]
            .iter()
            .map(|t| String::from_utf8_lossy(t.text).into_owned())
            .collect::<Vec<_>>()
            .join(" ");
        self.header = Some(FapHeader {
            version: String::from_utf8_lossy(version.text).into_owned(),
            name,
            fps,
            declared_frames: declared,
        });
        self.state = State::Mask;
        Ok(())
    }

    fn parse_mask(&mut self, tokens: Tokens<'_>) -> Result<(), TextError> {
        let line = self.line_no;
        let mut mask = FapMask::EMPTY;
        let mut count = 0usize;
        let mut last_col = 1;
        for tok in tokens {
            count += 1;
            last_col = tok.end_column();
            let bit = match tok.text {
                b"0" => false,
                b"1" => true,
                _ => return Err(TextError::unexpected(line, tok.column, "a mask entry 0 or 1", quote(tok.text))),
            };
            if count > 69 || self.dialect.is_some_and(|d| count > d.mask_len()) {
                let n = self.dialect.map_or(69, Dialect::mask_len);
                return Err(TextError::unexpected(
                    line,
                    tok.column,
                    format!("end of a {n}-entry mask line"),
                    quote(tok.text),
                ));
            }
            if count == 69 {
                if bit {
                    return Err(TextError::unexpected(
                        line,
                        tok.column,
                        "0 as entry 69 of a Greta mask (there is no FAP69)",
                        "'1'",
                    ));
                }
            } else {
                mask.set(count as u8, bit);
            }
        }
        let dialect = match (self.dialect, count) {
            (Some(d), n) if n == d.mask_len() => d,
            (None, 68) => Dialect::Reference,
            (None, 69) => Dialect::Greta,
            (d, n) => {
                let expected = match d {
                    Some(d) => format!("{} mask entries ({} dialect)", d.mask_len(), d.name()),
                    None => "68 mask entries (reference dialect) or 69 (Greta)".to_string(),
                };
                return Err(TextError::unexpected(line, last_col, expected, format!("{n}")));
            }
        };
        self.dialect = Some(dialect);
        self.state = State::Values { mask, mask_line: line };
        Ok(())
    }

    fn parse_values(&mut self, mut tokens: Tokens<'_>, mask: FapMask) -> Result<(), TextError> {
        let line = self.line_no;
        let dialect = self.dialect.unwrap_or(Dialect::Reference);
        let number_tok = tokens.next().expect("a non-blank line has a token");
        let number = parse_unsigned(number_tok.text).and_then(|n| u32::try_from(n).ok()).ok_or_else(|| {
            TextError::unexpected(
                line,
                number_tok.column,
                "a frame number (a whole number below 2^32)",
                quote(number_tok.text),
            )
        })?;
        if let Some(last) = self.last_number
            && number <= last
        {
            return Err(TextError::unexpected(
                line,
                number_tok.column,
                format!("a frame number above the previous one ({last})"),
                quote(number_tok.text),
            ));
        }
        if self.frames_seen >= self.options.max_frames {
            return Err(TextError {
                line,
                column: 1,
                kind: TextErrorKind::TooManyFrames { limit: self.options.max_frames },
            });
        }
        let fps = self.header.as_ref().map_or(FrameRate::per_second(25), |h| h.fps);
        let mut frame = FapFrame { number, time_us: fps.frame_time_us(u64::from(number)), mask, ..FapFrame::default() };
        let mut end_col = number_tok.end_column();
        for n in mask.iter() {
            match (n, dialect) {
                (1, Dialect::Reference) => {
                    let s1 = small_field(
                        next_token("viseme_select1 of FAP1", &mut tokens, &mut end_col, line)?,
                        "viseme_select1",
                        MAX_VISEME,
                        line,
                    )?;
                    let s2 = small_field(
                        next_token("viseme_select2 of FAP1", &mut tokens, &mut end_col, line)?,
                        "viseme_select2",
                        MAX_VISEME,
                        line,
                    )?;
                    let blend = small_field(
                        next_token("viseme_blend of FAP1", &mut tokens, &mut end_col, line)?,
                        "viseme_blend",
                        MAX_INTENSITY,
                        line,
                    )?;
                    let def = small_field(
                        next_token("viseme_def of FAP1", &mut tokens, &mut end_col, line)?,
                        "viseme_def",
                        1,
                        line,
                    )?;
                    frame.viseme = Viseme { select1: s1, select2: s2, blend, def: def == 1 };
                }
                (2, Dialect::Reference) => {
                    let s1 = small_field(
                        next_token("expression_select1 of FAP2", &mut tokens, &mut end_col, line)?,
                        "expression_select1",
                        MAX_EXPRESSION,
                        line,
                    )?;
                    let i1 = small_field(
                        next_token("expression_intensity1 of FAP2", &mut tokens, &mut end_col, line)?,
                        "expression_intensity1",
                        MAX_INTENSITY,
                        line,
                    )?;
                    let s2 = small_field(
                        next_token("expression_select2 of FAP2", &mut tokens, &mut end_col, line)?,
                        "expression_select2",
                        MAX_EXPRESSION,
                        line,
                    )?;
                    let i2 = small_field(
                        next_token("expression_intensity2 of FAP2", &mut tokens, &mut end_col, line)?,
                        "expression_intensity2",
                        MAX_INTENSITY,
                        line,
                    )?;
                    let init = small_field(
                        next_token("init_face of FAP2", &mut tokens, &mut end_col, line)?,
                        "init_face",
                        1,
                        line,
                    )?;
                    let def = small_field(
                        next_token("expression_def of FAP2", &mut tokens, &mut end_col, line)?,
                        "expression_def",
                        1,
                        line,
                    )?;
                    frame.expression = Expression {
                        select1: s1,
                        intensity1: i1,
                        select2: s2,
                        intensity2: i2,
                        init_face: init == 1,
                        def: def == 1,
                    };
                }
                (1, Dialect::Greta) => {
                    let v = small_field(
                        next_token("the viseme of FAP1", &mut tokens, &mut end_col, line)?,
                        "a viseme",
                        MAX_VISEME,
                        line,
                    )?;
                    frame.viseme = Viseme::greta(v);
                }
                (2, Dialect::Greta) => {
                    let v = small_field(
                        next_token("the expression of FAP2", &mut tokens, &mut end_col, line)?,
                        "an expression",
                        MAX_EXPRESSION,
                        line,
                    )?;
                    frame.expression = Expression::greta(v);
                }
                _ => {
                    let tok = match tokens.next() {
                        Some(t) => {
                            end_col = t.end_column();
                            t
                        }
                        None => {
                            let what = format!("the value of FAP{n}");
                            return Err(TextError::unexpected(line, end_col, what, "end of line"));
                        }
                    };
                    let (value, rounded) = parse_value(tok.text).ok_or_else(|| {
                        TextError::unexpected(
                            line,
                            tok.column,
                            format!("a number within ±{MAX_FAP_VALUE} for FAP{n}"),
                            quote(tok.text),
                        )
                    })?;
                    self.rounded_values += u64::from(rounded);
                    frame.values[usize::from(n) - 1] = value;
                }
            }
        }
        if let Some(extra) = tokens.next() {
            return Err(TextError::unexpected(
                line,
                extra.column,
                format!("end of line after the {} value(s) the mask asks for", mask.len()),
                quote(extra.text),
            ));
        }
        self.last_number = Some(number);
        self.frames_seen += 1;
        self.ready.push_back(frame);
        self.state = State::Mask;
        Ok(())
    }
}

impl Viseme {
    /// The viseme a Greta file's single FAP1 integer stands for: `select1` at full blend.
    pub fn greta(viseme: u8) -> Self {
        Viseme { select1: viseme, select2: 0, blend: MAX_INTENSITY, def: false }
    }
}

impl Expression {
    /// The expression a Greta file's single FAP2 integer stands for: `select1` at full intensity.
    pub fn greta(expression: u8) -> Self {
        Expression { select1: expression, intensity1: MAX_INTENSITY, ..Expression::default() }
    }
}

fn next_token<'a>(what: &str, tokens: &mut Tokens<'a>, end_col: &mut u64, line: u64) -> Result<Token<'a>, TextError> {
    match tokens.next() {
        Some(t) => {
            *end_col = t.end_column();
            Ok(t)
        }
        None => Err(TextError::unexpected(line, *end_col, what.to_string(), "end of line")),
    }
}

fn small_field(tok: Token<'_>, name: &str, max: u8, line: u64) -> Result<u8, TextError> {
    parse_unsigned(tok.text)
        .filter(|&v| v <= u64::from(max))
        .map(|v| v as u8)
        .ok_or_else(|| TextError::unexpected(line, tok.column, format!("{name} in 0..={max}"), quote(tok.text)))
}

fn parse_unsigned(text: &[u8]) -> Option<u64> {
    let digits = text.strip_prefix(b"+").unwrap_or(text);
    if digits.is_empty() || digits.len() > 19 || !digits.iter().all(u8::is_ascii_digit) {
        return None;
    }
    std::str::from_utf8(digits).ok()?.parse().ok()
}

/// An integer, or a float rounded half away from zero (`true` when it was not integral).
fn parse_value(text: &[u8]) -> Option<(i32, bool)> {
    let (negative, digits) = match text.first()? {
        b'-' => (true, &text[1..]),
        b'+' => (false, &text[1..]),
        _ => (false, text),
    };
    if !digits.is_empty() && digits.len() <= 9 && digits.iter().all(u8::is_ascii_digit) {
        let mut v: i32 = 0;
        for &d in digits {
            v = v * 10 + i32::from(d - b'0');
        }
        let v = if negative { -v } else { v };
        return (v.abs() <= MAX_FAP_VALUE).then_some((v, false));
    }
    // Floats: digits, one '.', an exponent; nothing Rust would also take such as "inf" or "nan".
    if !text.iter().all(|b| b.is_ascii_digit() || matches!(b, b'.' | b'-' | b'+' | b'e' | b'E')) {
        return None;
    }
    let f: f64 = std::str::from_utf8(text).ok()?.parse().ok()?;
    if !f.is_finite() || f.abs() > f64::from(MAX_FAP_VALUE) {
        return None;
    }
    let r = f.round();
    Some((r as i32, r != f))
}

#[derive(Clone, Copy, Debug)]
struct Token<'a> {
    text: &'a [u8],
    column: u64,
}

impl Token<'_> {
    fn end_column(&self) -> u64 {
        self.column + self.text.len() as u64
    }
}

/// Whitespace-separated tokens of one line, with their 1-based byte columns.
struct Tokens<'a> {
    line: &'a [u8],
    pos: usize,
}

impl<'a> Tokens<'a> {
    fn new(line: &'a [u8]) -> Self {
        Tokens { line, pos: 0 }
    }
}

impl<'a> Iterator for Tokens<'a> {
    type Item = Token<'a>;

    fn next(&mut self) -> Option<Token<'a>> {
        let rest = &self.line[self.pos..];
        let start = self.pos + rest.iter().position(|b| !b.is_ascii_whitespace())?;
        let len = self.line[start..].iter().position(u8::is_ascii_whitespace).unwrap_or(self.line.len() - start);
        self.pos = start + len;
        Some(Token { text: &self.line[start..start + len], column: start as u64 + 1 })
    }
}

/// Parses a whole `.fap` file held in memory.
pub fn parse(bytes: &[u8], options: &ParseOptions) -> Result<FapFile, TextError> {
    let mut decoder = TextDecoder::new(options.clone());
    decoder.feed(bytes)?;
    decoder.finish()?;
    let mut frames = Vec::new();
    while let Some(f) = decoder.next_frame() {
        frames.push(f);
    }
    Ok(FapFile {
        header: decoder.header.clone().expect("finish() checked the header"),
        dialect: decoder.dialect.unwrap_or(Dialect::Reference),
        line_ending: decoder.line_ending.unwrap_or_default(),
        frames,
        rounded_values: decoder.rounded_values,
    })
}
