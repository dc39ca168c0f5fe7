//! The protobuf wire format, as far as ONNX files need it: varints,
//! length-delimited fields (strings, bytes, nested messages) and fixed32.

#[derive(Debug, Default, Clone)]
pub struct Message {
    buf: Vec<u8>,
}

fn put_varint(buf: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        buf.push((v as u8) | 0x80);
        v >>= 7;
    }
    buf.push(v as u8);
}

impl Message {
    fn key(&mut self, field: u32, wire_type: u8) {
        put_varint(
            &mut self.buf,
            (u64::from(field) << 3) | u64::from(wire_type),
        );
    }

    /// Wire type 0.
    pub fn varint(&mut self, field: u32, v: u64) {
        self.key(field, 0);
        put_varint(&mut self.buf, v);
    }

    /// Wire type 5.
    pub fn fixed32(&mut self, field: u32, v: u32) {
        self.key(field, 5);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// Wire type 2.
    pub fn bytes(&mut self, field: u32, data: &[u8]) {
        self.key(field, 2);
        put_varint(&mut self.buf, data.len() as u64);
        self.buf.extend_from_slice(data);
    }

    pub fn string(&mut self, field: u32, s: &str) {
        self.bytes(field, s.as_bytes());
    }

    pub fn message(&mut self, field: u32, m: &Message) {
        self.bytes(field, &m.buf);
    }

    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encodes_the_protobuf_documentation_examples() {
        // From the protobuf encoding guide: field 1 = 150 is 08 96 01;
        // field 2 = "testing" is 12 07 74 65 73 74 69 6e 67.
        let mut m = Message::default();
        m.varint(1, 150);
        m.string(2, "testing");
        assert_eq!(
            m.into_bytes(),
            [
                0x08, 0x96, 0x01, 0x12, 0x07, b't', b'e', b's', b't', b'i', b'n', b'g'
            ]
        );
        let mut f = Message::default();
        f.fixed32(2, 1.0f32.to_bits());
        assert_eq!(f.into_bytes(), [0x15, 0x00, 0x00, 0x80, 0x3f]);
    }
}
