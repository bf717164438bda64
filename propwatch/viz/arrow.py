"""Compact Rerun columns built directly in Arrow: bar chart values and raw-signal scalars.

``rr.BarChart.columns`` takes one 1-D tensor only and converting rows one by one costs ~0.13 ms
each (a 120 s flight has ~8000 channel-windows, about 1 s); building the Arrow arrays from one
(W, n) block takes ~2 ms and gives an identical array (tested against the per-row conversion).

Both are narrower than Rerun's defaults, which is most of a recording's size: raw signals as
float32 (Rerun's ``Scalars`` are float64; its time series view plots float32 as well) and bar
values as float16 (three significant digits, for bars a few hundred pixels tall).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pyarrow as pa
import rerun as rr


@lru_cache(maxsize=1)
def _tensor_type() -> pa.DataType:
    one = rr.components.TensorDataBatch(rr.encodings.TensorData(array=np.zeros(1, np.float32)))
    return one.as_arrow_array().type


#: TensorData buffer variants by numpy dtype.
_VARIANTS = {np.dtype(np.float16): "F16", np.dtype(np.float32): "F32"}


class TensorRows:
    """W one-dimensional tensors of length n (float32, or float16 when ``dtype`` says so), as a
    ``ComponentBatchLike``."""

    def __init__(self, values: np.ndarray, dtype: type = np.float32) -> None:
        if np.dtype(dtype) not in _VARIANTS:
            raise ValueError(f"TensorRows holds float16 or float32, not {np.dtype(dtype)}")
        self.values = np.ascontiguousarray(values, dtype=dtype)
        if self.values.ndim != 2:
            raise ValueError(f"TensorRows needs (W, n) values, got shape {self.values.shape}")

    def as_arrow_array(self) -> pa.Array:
        w, n = self.values.shape
        typ = _tensor_type()
        shape_t = typ.field("shape").type
        union_t = typ.field("buffer").type
        row_offsets = pa.py_buffer(np.arange(w + 1, dtype=np.int32))
        shape = pa.Array.from_buffers(shape_t, w, [None, row_offsets], children=[pa.array(np.full(w, n, np.uint64))])
        children = []
        variant = _VARIANTS[self.values.dtype]
        code = None
        for i in range(union_t.num_fields):
            field = union_t.field(i)
            if field.name == variant:
                code = union_t.type_codes[i]
                offsets = pa.py_buffer(np.arange(w + 1, dtype=np.int32) * n)
                children.append(
                    pa.Array.from_buffers(field.type, w, [None, offsets], children=[pa.array(self.values.ravel())])
                )
            else:
                children.append(pa.array([], field.type))
        assert code is not None, f"Rerun's TensorData buffer has no {variant} variant"
        buffer = pa.Array.from_buffers(
            union_t,
            w,
            [None, pa.py_buffer(np.full(w, code, np.int8)), pa.py_buffer(np.arange(w, dtype=np.int32))],
            children=children,
        )
        names = pa.nulls(w, typ.field("names").type)
        return pa.StructArray.from_arrays([shape, names, buffer], fields=[typ.field(i) for i in range(typ.num_fields)])


def bar_chart_column(values: np.ndarray) -> rr.ComponentColumn:
    """A ``BarChart:values`` column: one bar chart of n float16 bars per row of (W, n) ``values``."""
    return rr.ComponentColumn(rr.BarChart.descriptor_values(), TensorRows(values, np.float16))


def scalars_column(values: np.ndarray) -> rr.ComponentColumn:
    """A float32 ``Scalars:scalars`` column: one row per sample of (N,) or (N, k) ``values``."""
    v = np.asarray(values, dtype=np.float32)
    rows = v.reshape(len(v), -1)
    batch = rr.AnyBatchValue(rr.Scalars.descriptor_scalars(), pa.array(np.ascontiguousarray(rows).ravel()))
    return rr.ComponentColumn(rr.Scalars.descriptor_scalars(), batch, lengths=np.full(len(rows), rows.shape[1]))
