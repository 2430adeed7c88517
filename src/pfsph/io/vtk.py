"""VTK XML particle snapshots (``.vtu``) and ParaView time-series collections (``.pvd``).

File layout written by :func:`write_snapshot` (VTK XML file-format, version 1.0)::

    <VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian"
             header_type="UInt64">
      <UnstructuredGrid>
        <FieldData>   TimeValue (Float64, 1 tuple), Step (Int64, 1 tuple)
        <Piece NumberOfPoints="n" NumberOfCells="n">
          <PointData> one DataArray per field
          <Points>    Float64, 3 components
          <Cells>     connectivity 0..n-1, offsets 1..n (Int64), types 1 = VTK_VERTEX (UInt8)

Encoding: every ``DataArray`` uses ``format="binary"``, i.e. *inline base64* without
compression.  The decoded byte stream of one array is an 8-byte little-endian unsigned
integer holding the number of data bytes (``header_type="UInt64"``) followed by the raw
little-endian array values; header and data are base64-encoded together as one stream,
exactly as VTK's own writer does for uncompressed data.  Inline base64 keeps the whole
file well-formed XML (parseable by any XML parser) at the cost of ~33 % size overhead
over raw appended data.

One ``VTK_VERTEX`` cell per particle makes ParaView render the particles directly
(e.g. with the "Points" or "Point Gaussian" representation) without a Glyph filter.
The field array "TimeValue" is what ParaView uses as the data set time.
"""
from __future__ import annotations

import base64
import os
import xml.etree.ElementTree as ElementTree
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from xml.sax.saxutils import quoteattr

import numpy as np

from pfsph.io.atomic import atomic_write_bytes, atomic_write_text

__all__ = ["Snapshot", "write_snapshot", "read_snapshot", "write_pvd"]

#: numpy dtype (little-endian) -> VTK XML type name, for all supported field dtypes.
_NUMPY_TO_VTK_TYPE: dict[np.dtype, str] = {
    np.dtype("<f8"): "Float64",
    np.dtype("<f4"): "Float32",
    np.dtype("<i4"): "Int32",
    np.dtype("<i8"): "Int64",
    np.dtype("u1"): "UInt8",
}
_VTK_TYPE_TO_NUMPY: dict[str, np.dtype] = {name: dt for dt, name in _NUMPY_TO_VTK_TYPE.items()}

#: Size header preceding every binary block (header_type="UInt64", little-endian).
_HEADER_DTYPE = np.dtype("<u8")

#: VTK cell type id of a single point cell.
VTK_VERTEX = 1

#: Names of the FieldData arrays holding the snapshot time [s] and step index.
TIME_ARRAY_NAME = "TimeValue"
STEP_ARRAY_NAME = "Step"


@dataclass
class Snapshot:
    """Particle data of one output time, as stored in a ``.vtu`` file.

    Attributes
    ----------
    positions:
        (n, 3) float64 particle positions [m].
    fields:
        Per-particle arrays by name, each of shape (n,) or (n, 3).
    time:
        Simulation time [s].
    step:
        Time-step index.
    """

    positions: np.ndarray
    fields: dict[str, np.ndarray] = field(default_factory=dict)
    time: float = 0.0
    step: int = 0

    @property
    def particle_count(self) -> int:
        """Number of particles n."""
        return int(self.positions.shape[0])


# ----------------------------------------------------------------------------- writing


def _encode_binary_block(values: np.ndarray) -> str:
    """Base64 text of ``UInt64 byte count + raw little-endian bytes`` of ``values``."""
    raw_bytes = np.ascontiguousarray(values).tobytes(order="C")
    header = np.array([len(raw_bytes)], dtype=_HEADER_DTYPE).tobytes()
    return base64.b64encode(header + raw_bytes).decode("ascii")


def _data_array_xml(
    name: str, values: np.ndarray, indent: str, write_tuple_count: bool = False
) -> str:
    """One ``<DataArray format="binary">`` element for a 1-D or (n, k) array.

    ``write_tuple_count`` adds the ``NumberOfTuples`` attribute, which VTK requires for
    FieldData arrays (they have no Piece to take the tuple count from).
    """
    vtk_type = _NUMPY_TO_VTK_TYPE[values.dtype]
    component_count = 1 if values.ndim == 1 else values.shape[1]
    attributes = [
        f'type="{vtk_type}"',
        f"Name={quoteattr(name)}",
        f'NumberOfComponents="{component_count}"',
    ]
    if write_tuple_count:
        attributes.append(f'NumberOfTuples="{values.shape[0]}"')
    attributes.append('format="binary"')
    return (
        f"{indent}<DataArray {' '.join(attributes)}>\n"
        f"{indent}  {_encode_binary_block(values)}\n"
        f"{indent}</DataArray>\n"
    )


def _as_little_endian(values: np.ndarray) -> np.ndarray:
    """``values`` with the same kind/size but little-endian byte order (no-op if already)."""
    if values.dtype.byteorder == ">":
        return values.astype(values.dtype.newbyteorder("<"))
    return values


def _validated_fields(fields: Mapping[str, np.ndarray], particle_count: int) -> dict[str, np.ndarray]:
    """Check names, dtypes and shapes of the point fields; return little-endian arrays."""
    checked: dict[str, np.ndarray] = {}
    for name, values in fields.items():
        if not isinstance(name, str) or not name:
            raise ValueError(f"field names must be non-empty strings, got {name!r}")
        array = _as_little_endian(np.asarray(values))
        if array.dtype not in _NUMPY_TO_VTK_TYPE:
            supported = ", ".join(str(dt) for dt in _NUMPY_TO_VTK_TYPE)
            raise ValueError(
                f"field {name!r} has unsupported dtype {array.dtype}; supported: {supported}"
            )
        is_scalar = array.shape == (particle_count,)
        is_vector = array.shape == (particle_count, 3)
        if not (is_scalar or is_vector):
            raise ValueError(
                f"field {name!r} has shape {array.shape}; expected ({particle_count},) "
                f"or ({particle_count}, 3) for {particle_count} particles"
            )
        checked[name] = array
    return checked


def write_snapshot(
    path: str | os.PathLike,
    positions: np.ndarray,
    fields: Mapping[str, np.ndarray],
    time: float,
    step: int,
) -> None:
    """Write particles as a VTK XML UnstructuredGrid (``.vtu``) file, atomically.

    Parameters
    ----------
    path:
        Output file name (conventionally ending in ``.vtu``).
    positions:
        (n, 3) particle positions [m]; stored as Float64 Points.
    fields:
        Per-particle arrays by name, shape (n,) or (n, 3), dtype float64, float32,
        int32, int64 or uint8.  Stored as PointData in the given order.
    time:
        Simulation time [s], stored as FieldData "TimeValue" (Float64).
    step:
        Time-step index, stored as FieldData "Step" (Int64).

    Raises
    ------
    ValueError
        If ``positions`` is not (n, 3) or a field has a wrong shape or dtype.
    """
    point_positions = np.asarray(positions)
    if point_positions.ndim != 2 or point_positions.shape[1] != 3:
        raise ValueError(f"positions must have shape (n, 3), got {point_positions.shape}")
    if not np.issubdtype(point_positions.dtype, np.floating):
        raise ValueError(f"positions must be floating point, got dtype {point_positions.dtype}")
    point_positions = point_positions.astype("<f8", copy=False)
    particle_count = point_positions.shape[0]
    point_fields = _validated_fields(fields, particle_count)

    connectivity = np.arange(particle_count, dtype="<i8")
    offsets = np.arange(1, particle_count + 1, dtype="<i8")
    cell_types = np.full(particle_count, VTK_VERTEX, dtype="u1")

    parts = [
        '<?xml version="1.0" encoding="UTF-8"?>\n',
        '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian"'
        ' header_type="UInt64">\n',
        "  <UnstructuredGrid>\n",
        "    <FieldData>\n",
        _data_array_xml(TIME_ARRAY_NAME, np.array([time], dtype="<f8"), "      ", True),
        _data_array_xml(STEP_ARRAY_NAME, np.array([step], dtype="<i8"), "      ", True),
        "    </FieldData>\n",
        f'    <Piece NumberOfPoints="{particle_count}" NumberOfCells="{particle_count}">\n',
        "      <PointData>\n",
    ]
    parts += [_data_array_xml(name, values, "        ") for name, values in point_fields.items()]
    parts += [
        "      </PointData>\n",
        "      <Points>\n",
        _data_array_xml("Points", point_positions, "        "),
        "      </Points>\n",
        "      <Cells>\n",
        _data_array_xml("connectivity", connectivity, "        "),
        _data_array_xml("offsets", offsets, "        "),
        _data_array_xml("types", cell_types, "        "),
        "      </Cells>\n",
        "    </Piece>\n",
        "  </UnstructuredGrid>\n",
        "</VTKFile>\n",
    ]
    atomic_write_bytes(path, "".join(parts).encode("utf-8"))


# ----------------------------------------------------------------------------- reading


def _decode_data_array(element: ElementTree.Element, expected_tuples: int | None) -> np.ndarray:
    """Decode one inline-base64 ``DataArray`` element written by :func:`write_snapshot`."""
    name = element.get("Name", "<unnamed>")
    if element.get("format") != "binary":
        raise ValueError(f"DataArray {name!r}: only format='binary' is supported")
    vtk_type = element.get("type")
    if vtk_type not in _VTK_TYPE_TO_NUMPY:
        raise ValueError(f"DataArray {name!r}: unsupported VTK type {vtk_type!r}")
    dtype = _VTK_TYPE_TO_NUMPY[vtk_type]
    decoded = base64.b64decode("".join((element.text or "").split()))
    header_size = _HEADER_DTYPE.itemsize
    if len(decoded) < header_size:
        raise ValueError(f"DataArray {name!r}: binary block shorter than its header")
    byte_count = int(np.frombuffer(decoded[:header_size], dtype=_HEADER_DTYPE)[0])
    payload = decoded[header_size:header_size + byte_count]
    if len(payload) != byte_count or byte_count % dtype.itemsize:
        raise ValueError(f"DataArray {name!r}: truncated or inconsistent binary block")
    values = np.frombuffer(payload, dtype=dtype).copy()
    component_count = int(element.get("NumberOfComponents", "1"))
    if component_count > 1:
        values = values.reshape(-1, component_count)
    if expected_tuples is not None and values.shape[0] != expected_tuples:
        raise ValueError(
            f"DataArray {name!r}: {values.shape[0]} tuples, expected {expected_tuples}"
        )
    return values


def read_snapshot(path: str | os.PathLike) -> Snapshot:
    """Read a ``.vtu`` particle snapshot written by :func:`write_snapshot`.

    Only the subset of the VTK XML format that :func:`write_snapshot` produces is
    supported (single piece, inline base64 uncompressed, UInt64 headers, little-endian).
    The returned arrays are bitwise identical to the ones written.
    """
    root = ElementTree.parse(os.fspath(path)).getroot()
    if root.get("type") != "UnstructuredGrid":
        raise ValueError(f"{path}: not a VTK UnstructuredGrid file")
    if root.get("byte_order") != "LittleEndian" or root.get("header_type") != "UInt64":
        raise ValueError(f"{path}: expected byte_order=LittleEndian and header_type=UInt64")
    if root.get("compressor"):
        raise ValueError(f"{path}: compressed VTK files are not supported")
    grid = root.find("UnstructuredGrid")
    piece = grid.find("Piece") if grid is not None else None
    if piece is None:
        raise ValueError(f"{path}: no UnstructuredGrid/Piece element")
    particle_count = int(piece.get("NumberOfPoints"))

    time_value, step_value = 0.0, 0
    field_data = grid.find("FieldData")
    if field_data is not None:
        for element in field_data.findall("DataArray"):
            if element.get("Name") == TIME_ARRAY_NAME:
                time_value = float(_decode_data_array(element, 1)[0])
            elif element.get("Name") == STEP_ARRAY_NAME:
                step_value = int(_decode_data_array(element, 1)[0])

    points_element = piece.find("Points/DataArray")
    if points_element is None:
        raise ValueError(f"{path}: no Points/DataArray element")
    positions = _decode_data_array(points_element, particle_count).reshape(particle_count, 3)

    point_fields: dict[str, np.ndarray] = {}
    point_data = piece.find("PointData")
    if point_data is not None:
        for element in point_data.findall("DataArray"):
            point_fields[element.get("Name")] = _decode_data_array(element, particle_count)
    return Snapshot(positions=positions, fields=point_fields, time=time_value, step=step_value)


# ----------------------------------------------------------------------------- collections


def write_pvd(path: str | os.PathLike, entries: Iterable[tuple[float, str]]) -> None:
    """Write a ParaView ``.pvd`` collection listing snapshot files by time, atomically.

    Parameters
    ----------
    path:
        Output ``.pvd`` file.
    entries:
        ``(time [s], file name)`` pairs, in the order they should be listed.  File names
        are written as given; make them relative to the directory of ``path`` so the
        output directory can be moved.
    """
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
        "  <Collection>",
    ]
    for time_value, file_name in entries:
        lines.append(
            f'    <DataSet timestep="{float(time_value)!r}" group="" part="0"'
            f" file={quoteattr(os.fspath(file_name))}/>"
        )
    lines += ["  </Collection>", "</VTKFile>", ""]
    atomic_write_text(path, "\n".join(lines))
