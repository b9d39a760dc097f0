//! Just enough protobuf to read MediaPipe's `GeometryPipelineMetadata`: its field 1 is the canonical
//! `Mesh3d` (field 1 vertex type, 2 primitive type, 3 the vertex buffer as floats, 4 the index
//! buffer as uint32s; each repeated field packed or not).

/// The canonical mesh: 5 floats a vertex (x, y, z, u, v) and triangle indices.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh3d {
    /// `VertexType` (0: position + texture coordinate).
    pub vertex_type: u64,
    /// `PrimitiveType` (0: triangle).
    pub primitive_type: u64,
    /// x, y, z, u, v per vertex.
    pub vertex_buffer: Vec<f32>,
    /// Three a triangle.
    pub index_buffer: Vec<u32>,
}

/// A field's payload.
enum Value<'a> {
    Varint(u64),
    Fixed32([u8; 4]),
    Fixed64,
    Bytes(&'a [u8]),
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Reader { bytes, at: 0 }
    }

    fn varint(&mut self) -> Result<u64, String> {
        let mut value = 0u64;
        for shift in (0..64).step_by(7) {
            let byte =
                *self.bytes.get(self.at).ok_or_else(|| format!("byte {}: a varint runs off the end", self.at))?;
            self.at += 1;
            value |= u64::from(byte & 0x7f) << shift;
            if byte < 0x80 {
                return Ok(value);
            }
        }
        Err(format!("byte {}: a varint longer than 10 bytes", self.at))
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        let end = end.ok_or_else(|| format!("byte {}: {n} bytes run off the end", self.at))?;
        let out = &self.bytes[self.at..end];
        self.at = end;
        Ok(out)
    }

    /// The next (field number, value), or `None` at the end.
    fn field(&mut self) -> Result<Option<(u64, Value<'a>)>, String> {
        if self.at == self.bytes.len() {
            return Ok(None);
        }
        let key = self.varint()?;
        let value = match key & 7 {
            0 => Value::Varint(self.varint()?),
            1 => {
                self.take(8)?;
                Value::Fixed64
            }
            2 => {
                let n = usize::try_from(self.varint()?).map_err(|e| e.to_string())?;
                Value::Bytes(self.take(n)?)
            }
            5 => Value::Fixed32(self.take(4)?.try_into().expect("four bytes")),
            w => return Err(format!("byte {}: wire type {w} is not read here", self.at)),
        };
        Ok(Some((key >> 3, value)))
    }
}

/// Reads the canonical mesh out of a `GeometryPipelineMetadata` message.
pub fn canonical_mesh(metadata: &[u8]) -> Result<Mesh3d, String> {
    let mut top = Reader::new(metadata);
    let mut mesh = None;
    while let Some((field, value)) = top.field()? {
        if let (1, Value::Bytes(b)) = (field, value) {
            mesh = Some(mesh3d(b)?);
        }
    }
    mesh.ok_or_else(|| "no canonical mesh (field 1)".to_string())
}

fn mesh3d(bytes: &[u8]) -> Result<Mesh3d, String> {
    let mut m = Mesh3d { vertex_type: 0, primitive_type: 0, vertex_buffer: Vec::new(), index_buffer: Vec::new() };
    let mut r = Reader::new(bytes);
    while let Some((field, value)) = r.field()? {
        match (field, value) {
            (1, Value::Varint(v)) => m.vertex_type = v,
            (2, Value::Varint(v)) => m.primitive_type = v,
            (3, Value::Fixed32(b)) => m.vertex_buffer.push(f32::from_le_bytes(b)),
            (3, Value::Bytes(b)) => {
                if b.len() % 4 != 0 {
                    return Err("a packed float buffer whose length is not a multiple of 4".into());
                }
                m.vertex_buffer.extend(b.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4"))));
            }
            (4, Value::Varint(v)) => m.index_buffer.push(u32::try_from(v).map_err(|e| e.to_string())?),
            (4, Value::Bytes(b)) => {
                let mut p = Reader::new(b);
                while p.at < b.len() {
                    m.index_buffer.push(u32::try_from(p.varint()?).map_err(|e| e.to_string())?);
                }
            }
            (1..=4, _) => return Err(format!("Mesh3d field {field} has an unexpected wire type")),
            _ => {}
        }
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_packed_and_unpacked_fields() {
        // Mesh3d { vertex_type 0, primitive_type 0, vertex_buffer [1.0, -2.5] unpacked,
        // index_buffer [0, 300] packed, then [7] unpacked }, wrapped as field 1, plus field 2.
        let mut mesh = vec![0x08, 0x00, 0x10, 0x00];
        for f in [1.0f32, -2.5] {
            mesh.push(0x1d);
            mesh.extend(f.to_le_bytes());
        }
        mesh.extend([0x22, 0x03, 0x00, 0xac, 0x02, 0x20, 0x07]);
        let mut top = vec![0x0a, mesh.len() as u8];
        top.extend(&mesh);
        top.extend([0x12, 0x01, 0x00]);
        let m = canonical_mesh(&top).unwrap();
        assert_eq!(m.vertex_buffer, [1.0, -2.5]);
        assert_eq!(m.index_buffer, [0, 300, 7]);
    }

    #[test]
    fn truncated_input_is_an_error() {
        assert!(canonical_mesh(&[0x0a, 0x05, 0x08]).is_err());
        assert!(canonical_mesh(&[0x0a, 0x80]).is_err());
    }
}
