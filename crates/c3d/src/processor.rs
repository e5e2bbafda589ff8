//! The three C3D processor formats and how each stores 16-bit integers and 32-bit floats.

/// Byte order and float format of a C3D file (parameter section byte 4).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Processor {
    /// Little-endian integers, IEEE floats (code 84).
    Intel,
    /// Little-endian integers, VAX F floats (code 85).
    Dec,
    /// Big-endian integers, IEEE floats (code 86; SGI/MIPS).
    Mips,
}

impl Processor {
    /// The processor of a parameter-section code, if it is one of the three.
    pub fn from_code(code: u8) -> Option<Processor> {
        match code {
            84 => Some(Processor::Intel),
            85 => Some(Processor::Dec),
            86 => Some(Processor::Mips),
            _ => None,
        }
    }

    /// The parameter-section code of this processor.
    pub fn code(self) -> u8 {
        match self {
            Processor::Intel => 84,
            Processor::Dec => 85,
            Processor::Mips => 86,
        }
    }

    /// Reads a u16 from two bytes.
    #[inline]
    pub fn u16(self, b: [u8; 2]) -> u16 {
        match self {
            Processor::Mips => u16::from_be_bytes(b),
            Processor::Intel | Processor::Dec => u16::from_le_bytes(b),
        }
    }

    /// Reads an i16 from two bytes.
    #[inline]
    pub fn i16(self, b: [u8; 2]) -> i16 {
        self.u16(b) as i16
    }

    /// Reads an f32 from four bytes.
    #[inline]
    pub fn f32(self, b: [u8; 4]) -> f32 {
        match self {
            Processor::Intel => f32::from_le_bytes(b),
            Processor::Mips => f32::from_be_bytes(b),
            Processor::Dec => dec_to_ieee(b),
        }
    }

    /// Writes a u16 as two bytes.
    pub fn u16_bytes(self, v: u16) -> [u8; 2] {
        match self {
            Processor::Mips => v.to_be_bytes(),
            Processor::Intel | Processor::Dec => v.to_le_bytes(),
        }
    }

    /// Writes an f32 as four bytes (values a VAX float cannot hold are clamped or flushed to 0).
    pub fn f32_bytes(self, v: f32) -> [u8; 4] {
        match self {
            Processor::Intel => v.to_le_bytes(),
            Processor::Mips => v.to_be_bytes(),
            Processor::Dec => ieee_to_dec(v),
        }
    }
}

/// VAX F float (16-bit words swapped; exponent bias 128 with mantissa in [0.5, 1)) to IEEE.
/// With the words swapped back the bit layout is IEEE's, and the value is 4x too large.
#[inline]
fn dec_to_ieee(b: [u8; 4]) -> f32 {
    let bits = u32::from_le_bytes([b[2], b[3], b[0], b[1]]);
    let exponent = (bits >> 23) & 0xff;
    match exponent {
        // VAX exponent 0 is zero (or a reserved operand, which we also read as zero).
        0 => 0.0,
        // Subtracting 2 from the exponent divides by 4 exactly.
        3.. => f32::from_bits(bits - (2 << 23)),
        // Results below IEEE's normal range: divide in floating point.
        _ => f32::from_bits(bits) / 4.0,
    }
}

/// IEEE to VAX F float, the inverse of [`dec_to_ieee`] on normal numbers.
fn ieee_to_dec(v: f32) -> [u8; 4] {
    let bits = if v == 0.0 || v.is_nan() {
        0
    } else {
        let scaled = v * 4.0;
        let scaled = if scaled.is_finite() {
            scaled
        } else {
            // Largest VAX float magnitude.
            f32::from_bits(0x7f7f_ffff).copysign(v)
        };
        let bits = scaled.to_bits();
        // Values too small for a VAX float (exponent 0 in VAX terms) flush to zero.
        if (bits >> 23) & 0xff == 0 {
            0
        } else {
            bits
        }
    };
    let le = bits.to_le_bytes();
    [le[2], le[3], le[0], le[1]]
}
