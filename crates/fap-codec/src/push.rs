//! What every push decoder in this crate has in common: it is fed chunks of any size, hands out
//! frames as they complete, and gives the same frames and the same error however its input was cut.

use crate::model::frame::FapFrame;

/// A push decoder: [`TextDecoder`](crate::text::TextDecoder), [`FbaDecoder`](crate::fba::FbaDecoder)
/// and [`StreamFileDecoder`](crate::wire::StreamFileDecoder).
pub trait FrameDecoder {
    /// What goes wrong, with where.
    type Error;

    /// Feeds the next chunk. After an error every call returns that error again.
    fn feed(&mut self, chunk: &[u8]) -> Result<(), Self::Error>;

    /// Ends the input; an error if it stopped inside a frame.
    fn finish(&mut self) -> Result<(), Self::Error>;

    /// The next complete frame, if one is ready.
    fn next_frame(&mut self) -> Option<FapFrame>;

    /// Feeds `chunks` in order and finishes, stopping at the first error: every frame that came out,
    /// and how the input ended.
    fn decode_chunks<'a>(
        &mut self,
        chunks: impl IntoIterator<Item = &'a [u8]>,
    ) -> (Vec<FapFrame>, Result<(), Self::Error>) {
        let mut frames = Vec::new();
        for chunk in chunks {
            let result = self.feed(chunk);
            while let Some(f) = self.next_frame() {
                frames.push(f);
            }
            if result.is_err() {
                return (frames, result);
            }
        }
        let result = self.finish();
        while let Some(f) = self.next_frame() {
            frames.push(f);
        }
        (frames, result)
    }
}

macro_rules! frame_decoder {
    ($ty:ty, $err:ty) => {
        impl FrameDecoder for $ty {
            type Error = $err;
            fn feed(&mut self, chunk: &[u8]) -> Result<(), $err> {
                <$ty>::feed(self, chunk)
            }
            fn finish(&mut self) -> Result<(), $err> {
                <$ty>::finish(self)
            }
            fn next_frame(&mut self) -> Option<FapFrame> {
                <$ty>::next_frame(self)
            }
        }
    };
}

frame_decoder!(crate::text::TextDecoder, crate::text::TextError);
frame_decoder!(crate::fba::FbaDecoder, crate::fba::FbaError);
frame_decoder!(crate::wire::StreamFileDecoder, crate::wire::WireError);
