//! The 512-byte C3D header block: where the sections are and the point/analog layout.

use crate::Processor;

/// Size of a C3D block, the unit of the header's section pointers.
pub const BLOCK: usize = 512;
/// Byte 2 of every C3D file.
pub const KEY: u8 = 0x50;

/// The header fields the reader uses, as stored (frame numbers 1-based).
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    /// First block of the parameter section (1-based).
    pub parameter_block: u8,
    /// Number of 3D points per frame.
    pub point_count: u16,
    /// Analog values stored per 3D frame (channels × samples per frame).
    pub analog_per_frame: u16,
    /// First frame number (1-based).
    pub first_frame: u16,
    /// Last frame number (1-based; 65535 may mean "see the parameters").
    pub last_frame: u16,
    /// Maximum interpolation gap, frames.
    pub max_gap: u16,
    /// Point scale; negative means points are stored as floats.
    pub scale: f32,
    /// First block of the data section (1-based).
    pub data_block: u16,
    /// Analog samples per 3D frame.
    pub analog_samples_per_frame: u16,
    /// 3D frame rate, Hz.
    pub frame_rate: f32,
}

impl Header {
    /// Decodes the header from the first block (at least [`BLOCK`] bytes).
    pub fn parse(block: &[u8], p: Processor) -> Header {
        let word = |i: usize| p.u16([block[2 * i], block[2 * i + 1]]);
        let float = |i: usize| {
            p.f32([
                block[2 * i],
                block[2 * i + 1],
                block[2 * i + 2],
                block[2 * i + 3],
            ])
        };
        Header {
            parameter_block: block[0],
            point_count: word(1),
            analog_per_frame: word(2),
            first_frame: word(3),
            last_frame: word(4),
            max_gap: word(5),
            scale: float(6),
            data_block: word(8),
            analog_samples_per_frame: word(9),
            frame_rate: float(10),
        }
    }

    /// Encodes the header as one block.
    pub fn to_block(&self, p: Processor) -> [u8; BLOCK] {
        let mut out = [0u8; BLOCK];
        let words = [
            (1, self.point_count),
            (2, self.analog_per_frame),
            (3, self.first_frame),
            (4, self.last_frame),
            (5, self.max_gap),
            (8, self.data_block),
            (9, self.analog_samples_per_frame),
        ];
        for (i, v) in words {
            out[2 * i..2 * i + 2].copy_from_slice(&p.u16_bytes(v));
        }
        out[12..16].copy_from_slice(&p.f32_bytes(self.scale));
        out[20..24].copy_from_slice(&p.f32_bytes(self.frame_rate));
        out[0] = self.parameter_block;
        out[1] = KEY;
        out
    }
}
