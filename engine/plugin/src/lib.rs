//! # handopt-plugin
//!
//! The C ABI through which third-party metrics cross into handopt (DESIGN 7.4).
//! This crate owns both sides of the boundary — the `#[repr(C)]` types, the
//! `export_metric!` macro for plugin authors, the loader — and is the only crate
//! allowed `unsafe`. What exists so far is the data layout of a grasp as seen
//! by a plugin: strided, host-owned f64 matrix views. The descriptor, macro and
//! loader are the plugin issue's work.

/// ABI major version; part of the entry symbol's name.
pub const ABI_VERSION: u32 = 1;

/// A read-only, strided view of an f64 matrix owned by the host, valid only
/// during one call: element (i, j) is at `data[i * row_stride + j * col_stride]`.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct MatView {
    /// First element.
    pub data: *const f64,
    /// Rows.
    pub nrows: usize,
    /// Columns.
    pub ncols: usize,
    /// Step between rows, in elements.
    pub row_stride: usize,
    /// Step between columns, in elements.
    pub col_stride: usize,
}

impl MatView {
    /// A view of a column-major nalgebra matrix (borrowing it).
    pub fn of(m: &handopt_core::nalgebra::DMatrix<f64>) -> Self {
        MatView {
            data: m.as_ptr(),
            nrows: m.nrows(),
            ncols: m.ncols(),
            row_stride: 1,
            col_stride: m.nrows(),
        }
    }

    /// Offset of element (i, j), or `None` outside the view.
    pub fn offset(&self, i: usize, j: usize) -> Option<usize> {
        (i < self.nrows && j < self.ncols).then(|| i * self.row_stride + j * self.col_stride)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_major_strides() {
        let m =
            handopt_core::nalgebra::DMatrix::from_row_slice(2, 3, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let v = MatView::of(&m);
        assert_eq!((v.nrows, v.ncols), (2, 3));
        let off = v.offset(1, 2).unwrap();
        assert_eq!(m.as_slice()[off], 6.0);
        assert!(v.offset(2, 0).is_none());
    }
}
