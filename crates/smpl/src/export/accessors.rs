//! The binary buffer of a glTF asset and its typed accessors: each push appends tightly
//! packed, 4-byte aligned buffer views and an accessor over them (with exact min/max on
//! request), dense or sparse over zeros.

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
        let view = self.view(data, target);
        self.accessor(data, Some(view), None, bounds)
    }

    /// Stores f32 `data` as a sparse accessor over implicit zeros (glTF 2.0 `accessor.sparse`,
    /// no base buffer view): the indices of the elements with any non-zero component and
    /// those elements' values, exactly. Falls back to [`push`](Self::push) when that is no
    /// smaller (few zero elements). Used for morph targets, which viewers read either way.
    pub fn push_sparse<const W: usize>(
        &mut self,
        data: &[[f32; W]],
        bounds: Bounds,
    ) -> json::Index<json::Accessor> {
        let mut nonzero: Vec<usize> = (0..data.len())
            .filter(|&i| data[i].iter().any(|&c| c != 0.0))
            .collect();
        // glTF asks for at least one sparse entry; an all-zero accessor stores element 0.
        if nonzero.is_empty() && !data.is_empty() {
            nonzero.push(0);
        }
        let wide = data.len() > usize::from(u16::MAX) + 1;
        let index_bytes = if wide { 4 } else { 2 };
        let element_bytes = 4 * W;
        if nonzero.len() * (index_bytes + element_bytes) >= data.len() * element_bytes {
            return self.push(data, Some(Target::ArrayBuffer), bounds);
        }
        let (indices, component_type) = if wide {
            let idx: Vec<[u32; 1]> = nonzero.iter().map(|&i| [i as u32]).collect();
            (self.view(&idx, None), ComponentType::U32)
        } else {
            let idx: Vec<[u16; 1]> = nonzero.iter().map(|&i| [i as u16]).collect();
            (self.view(&idx, None), ComponentType::U16)
        };
        let values: Vec<[f32; W]> = nonzero.iter().map(|&i| data[i]).collect();
        let values = self.view(&values, None);
        let sparse = json::accessor::sparse::Sparse {
            count: USize64::from(nonzero.len()),
            indices: json::accessor::sparse::Indices {
                buffer_view: indices,
                byte_offset: USize64(0),
                component_type: Valid(json::accessor::IndexComponentType(component_type)),
                extensions: None,
                extras: Default::default(),
            },
            values: json::accessor::sparse::Values {
                buffer_view: values,
                byte_offset: USize64(0),
                extensions: None,
                extras: Default::default(),
            },
            extensions: None,
            extras: Default::default(),
        };
        self.accessor(data, None, Some(sparse), bounds)
    }

    /// Appends `data` tightly packed at the next 4-byte boundary as one buffer view.
    fn view<C: Component, const W: usize>(
        &mut self,
        data: &[[C; W]],
        target: Option<Target>,
    ) -> json::Index<json::buffer::View> {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        for element in data {
            for &c in element {
                c.put(&mut self.bin);
            }
        }
        self.root.push(json::buffer::View {
            buffer: json::Index::new(0),
            byte_length: USize64::from(self.bin.len() - offset),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: target.map(Valid),
            extensions: None,
            extras: Default::default(),
        })
    }

    /// The accessor of `data`'s type and length over `view` and/or `sparse` storage.
    fn accessor<C: Component, const W: usize>(
        &mut self,
        data: &[[C; W]],
        view: Option<json::Index<json::buffer::View>>,
        sparse: Option<json::accessor::sparse::Sparse>,
        bounds: Bounds,
    ) -> json::Index<json::Accessor> {
        let (min, max) = match bounds {
            Bounds::With => min_max(data),
            Bounds::Without => (None, None),
        };
        self.root.push(json::Accessor {
            buffer_view: view,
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
            sparse,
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
