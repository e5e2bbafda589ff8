//! The binary buffer of a glTF asset and its typed accessors: each push appends one tightly
//! packed, 4-byte aligned buffer view and an accessor over it (with exact min/max on request).

use gltf_json as json;
use json::accessor::{ComponentType, GenericComponentType, Type};
use json::buffer::Target;
use json::validation::{Checked::Valid, USize64};

/// A component type glTF stores: f32, u16 or u32, written little-endian.
pub(crate) trait Component: Copy + PartialOrd + Into<f64> {
    const TYPE: ComponentType;
    fn put(self, out: &mut Vec<u8>);
}

impl Component for f32 {
    const TYPE: ComponentType = ComponentType::F32;
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

impl Component for u16 {
    const TYPE: ComponentType = ComponentType::U16;
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

impl Component for u32 {
    const TYPE: ComponentType = ComponentType::U32;
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

/// Whether an accessor gets `min`/`max` (required on POSITION and animation inputs).
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum Bounds {
    With,
    Without,
}

/// Appends buffer views and accessors to `root`, collecting the bytes of its single buffer.
pub(crate) struct BufferBuilder<'a> {
    pub root: &'a mut json::Root,
    pub bin: Vec<u8>,
}

impl BufferBuilder<'_> {
    /// Stores `data` (elements of `W` components: 1 scalar, 3 vec3, 4 vec4, 16 mat4) and
    /// returns the accessor over it.
    pub fn push<C: Component, const W: usize>(
        &mut self,
        data: &[[C; W]],
        target: Option<Target>,
        bounds: Bounds,
    ) -> json::Index<json::Accessor> {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        for element in data {
            for &c in element {
                c.put(&mut self.bin);
            }
        }
        let view = self.root.push(json::buffer::View {
            buffer: json::Index::new(0),
            byte_length: USize64::from(self.bin.len() - offset),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: target.map(Valid),
            extensions: None,
            extras: Default::default(),
        });
        let (min, max) = match bounds {
            Bounds::With => min_max(data),
            Bounds::Without => (None, None),
        };
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(data.len()),
            component_type: Valid(GenericComponentType(C::TYPE)),
            extensions: None,
            extras: Default::default(),
            type_: Valid(accessor_type(W)),
            min,
            max,
            name: None,
            normalized: false,
            sparse: None,
        })
    }
}

/// The accessor type of `W`-component elements.
fn accessor_type(width: usize) -> Type {
    match width {
        1 => Type::Scalar,
        2 => Type::Vec2,
        3 => Type::Vec3,
        4 => Type::Vec4,
        16 => Type::Mat4,
        _ => unreachable!("no glTF accessor type has {width} components"),
    }
}

/// Component-wise min and max of `data` as JSON arrays (absent for empty data).
fn min_max<C: Component, const W: usize>(
    data: &[[C; W]],
) -> (Option<json::Value>, Option<json::Value>) {
    let Some(first) = data.first() else {
        return (None, None);
    };
    let (mut lo, mut hi) = (*first, *first);
    for element in data {
        for c in 0..W {
            if element[c] < lo[c] {
                lo[c] = element[c];
            }
            if element[c] > hi[c] {
                hi[c] = element[c];
            }
        }
    }
    let to_json = |v: [C; W]| json::Value::from(v.iter().map(|&c| c.into()).collect::<Vec<f64>>());
    (Some(to_json(lo)), Some(to_json(hi)))
}
