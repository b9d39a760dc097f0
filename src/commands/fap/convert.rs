//! `facecast fap convert`.

use std::path::Path;
use std::process::ExitCode;

use fap_codec::text::{Dialect, Numbering};

use super::DialectArg;
use super::load::{self, Format};

pub fn run(
    input: &Path,
    output: &Path,
    dialect: DialectArg,
    quant: Option<u8>,
    renumber: bool,
) -> Result<ExitCode, String> {
    let out_format = Format::from_extension(output)?;
    if quant.is_some() && out_format == Format::Text {
        return Err(format!("{}: --quant applies to .fba and .fcs output, not .fap text", output.display()));
    }
    if renumber && out_format != Format::Text {
        return Err(format!("{}: --renumber applies to .fap text output, not .fba or .fcs", output.display()));
    }
    let loaded = load::load(input)?;
    let dialect = match dialect {
        DialectArg::Reference => Dialect::Reference,
        DialectArg::Greta => Dialect::Greta,
    };
    // The text writer derives the header's frame count from the frame numbers it writes.
    let numbering = if renumber { Numbering::FromZero } else { Numbering::Keep };
    let bytes = load::encode(out_format, &loaded.header, &loaded.frames, dialect, numbering, quant.unwrap_or(0))
        .map_err(|e| format!("{}: {e}", output.display()))?;
    std::fs::write(output, &bytes).map_err(|e| format!("{}: cannot write: {e}", output.display()))?;
    if loaded.rounded_values > 0 {
        eprintln!(
            "{}: note: {} non-integral values were rounded to whole FAP units",
            input.display(),
            loaded.rounded_values
        );
    }
    Ok(ExitCode::SUCCESS)
}
