//! The properties the fuzz targets check (`fuzz/fuzz_targets/protocol_*.rs`), kept in the library
//! so that `fuzz/` and the corpus replay test (`tests/fuzz_corpus.rs`) run exactly the same code.
//! Each function takes arbitrary bytes and panics only when a property is broken — which is a bug
//! in this crate.

use crate::{
    DataFrame, MAX_TAG_BYTES, data_frame, image_frame, parse_client_message, parse_data_frame, parse_server_message,
    split_data_frame,
};

/// A text frame that parses as a client or a server message writes back to JSON that parses to
/// the same message; no text panics either parser.
pub fn control_message(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(message) = parse_client_message(text) {
        let again = parse_client_message(&message.to_json()).expect("a written client message parses");
        assert_eq!(again, message);
    }
    if let Ok(message) = parse_server_message(text) {
        let again = parse_server_message(&message.to_json()).expect("a written server message parses");
        assert_eq!(again, message);
    }
}

/// A data frame that parses writes back, in the shortest form, to one that parses the same; a
/// tag that reads takes at most [`MAX_TAG_BYTES`] and leaves the rest of the frame as it was.
pub fn data_frame_parse(data: &[u8]) {
    if let Ok((_, rest)) = split_data_frame(data) {
        let used = data.len() - rest.len();
        assert!((1..=MAX_TAG_BYTES).contains(&used), "a tag of {used} bytes");
        assert_eq!(&data[used..], rest);
    }
    match parse_data_frame(data) {
        Ok(DataFrame::Packet { stream, packet }) => {
            assert_ne!(stream, crate::IMAGE_TAG, "tag 0 is an image");
            let written = data_frame(stream, packet);
            assert_eq!(parse_data_frame(&written), Ok(DataFrame::Packet { stream, packet }));
            assert!(written.len() <= data.len(), "the shortest form is never longer");
        }
        Ok(DataFrame::Image { header, image }) => {
            let written = image_frame(&header, image);
            assert_eq!(parse_data_frame(&written), Ok(DataFrame::Image { header, image }));
        }
        Err(_) => {}
    }
}
