"""Mangled dumps (cut, bytes replaced, lines deleted or repeated, garbage tokens) must give
frames that hold their invariants or a ContactnetError, never another exception."""

from __future__ import annotations

import gzip
import random
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from contactnet.errors import ContactnetError
from contactnet.io import (ATOMS, CONTACTS, iter_atom_frames, iter_contact_frames, kind_of, names_compute_columns,
                           pair_columns, read_atoms, read_contacts)
from contactnet.io.frames import AtomFrame, ContactFrame
from test_io_support import (atom_frame_text, atom_table, compute_header, contact_rows, frame_text,
                             legacy_vtk_atoms, legacy_vtk_contacts, vtp_contacts, vtu_atoms)

# every test on both row parsers (conftest.parse_path): the same frames and the same errors
pytestmark = pytest.mark.usefixtures("parse_path")

KEYWORDS = "pos id force delta"
GARBAGE = [b"nan", b"inf", b"abc", b"1e400", b"1.23457e+06", b"-", b"ITEM:", b"ITEM: TIMESTEP", b"1_0",
           b"0x1f", b"3.5", b"", b"\x00", b"\xff\xfe", b"<", b"</VTKFile>", b"POINTS", b"99999999999"]
BYTES = b"0123456789.-+eE \n\tnaIiTEM:<>/\"=\x00\xff"


def _vtk_inputs():
    rng = np.random.default_rng(0)
    points, ids = rng.uniform(-1, 1, (4, 3)), rng.permutation(4) + 1
    radius, v = rng.uniform(0.1, 0.2, 4), rng.normal(size=(4, 3))
    arrays = {"id1": np.array([1, 2, 3]), "id2": np.array([4, 4, 1]), "force": rng.normal(size=(3, 3)),
              "delta": rng.uniform(0, 1e-3, 3)}
    pos_i, pos_j = rng.uniform(-1, 1, (3, 3)), rng.uniform(-1, 1, (3, 3))
    return points, ids, radius, v, pos_i, pos_j, arrays


def _bases() -> dict[str, bytes]:
    atoms = "".join(atom_frame_text(ts, atom_table(4, seed=ts)) for ts in (0, 10, 20))
    names = pair_columns(KEYWORDS)
    pairs = "".join(frame_text(ts, compute_header(len(names)), contact_rows(names, 3, seed=ts)[0], section="ENTRIES")
                    for ts in (0, 10))
    points, ids, radius, v, pos_i, pos_j, arrays = _vtk_inputs()
    return {"atoms.txt": atoms.encode(), "pairs.txt": pairs.encode(), "atoms.txt.gz": gzip.compress(atoms.encode()),
            "atoms_5.vtk": legacy_vtk_atoms(points, ids, radius, v).encode(),
            "pairs_5.vtk": legacy_vtk_contacts(pos_i, pos_j, arrays).encode(),
            "pairs_5.vtp": vtp_contacts(pos_i, pos_j, arrays).encode(),
            "atoms_5.vtu": vtu_atoms(points, ids, radius, v).encode(),
            "pairs_5.vtk.gz": gzip.compress(legacy_vtk_contacts(pos_i, pos_j, arrays).encode()),
            "pairs_5.vtp.gz": gzip.compress(vtp_contacts(pos_i, pos_j, arrays).encode())}


BASES = _bases()


@st.composite
def _mangled(draw, data: bytes) -> bytes:
    # Positions come from a seeded Random: hypothesis's own integers (and its randoms()) favour
    # the start of a range, which would leave the rows, most of a dump, almost untouched.
    rng = random.Random(draw(st.integers(0, 2**32 - 1)))
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["cut", "byte", "delete", "repeat", "garbage"]))
        lines = data.split(b"\n")
        if kind == "cut":
            data = data[:rng.randrange(len(data) + 1)]
        elif kind == "byte" and data:
            at = rng.randrange(len(data))
            data = data[:at] + draw(st.sampled_from(list(BYTES)) | st.integers(0, 255)).to_bytes(1, "big") + data[at + 1:]
        elif kind in ("delete", "repeat"):
            at = rng.randrange(len(lines))
            lines[at:at + 1] = [] if kind == "delete" else [lines[at], lines[at]]
            data = b"\n".join(lines)
        elif kind == "garbage":
            at = rng.randrange(len(lines))
            words = lines[at].split(b" ")
            words.insert(rng.randrange(len(words) + 1), draw(st.sampled_from(GARBAGE)))
            lines[at] = b" ".join(words)
            data = b"\n".join(lines)
    return data


def _check_atoms(frame: AtomFrame) -> None:
    assert frame.ids.dtype == np.int64 and len(np.unique(frame.ids)) == frame.n
    assert frame.positions.shape == (frame.n, 3) and np.isfinite(frame.positions).all()
    assert frame.radii.shape == (frame.n,) and (frame.radii > 0).all()


def _check_contacts(frame: ContactFrame) -> None:
    assert frame.id_i.dtype == np.int64 and frame.id_i.shape == frame.id_j.shape == (frame.n,)
    assert frame.pos_i.shape == (frame.n, 3) and np.isfinite(frame.pos_i).all()
    assert all(np.isfinite(v).all() for v in frame.columns.values())


def _read_everything(path: Path, skip: bool) -> None:
    if "atoms" in path.name:
        for frame in iter_atom_frames(path, skip_incomplete=skip):
            _check_atoms(frame)
        _check_atoms(read_atoms(path, skip_incomplete=skip))
        _check_atoms(read_atoms(path, frame=10 if ".txt" in path.name else 5, skip_incomplete=skip))
    else:
        for frame in iter_contact_frames(path, keywords=KEYWORDS, skip_incomplete=skip):
            _check_contacts(frame)
        _check_contacts(read_contacts(path, keywords=KEYWORDS, skip_incomplete=skip))


def _only_contactnet_errors(name: str, data: bytes, skip: bool) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / name
        path.write_bytes(data)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # skip_incomplete warns by design
            try:
                _read_everything(path, skip)
            except ContactnetError:
                pass


def test_bases_are_valid():
    # Without this, a base that is already broken would make every mangled case trivially pass.
    for name, data in BASES.items():
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / name
            path.write_bytes(data)
            _read_everything(path, skip=False)


FAST = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
SLOWER = settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@pytest.mark.parametrize("name", ["atoms.txt", "pairs.txt", "atoms.txt.gz"])
@FAST
@given(data=st.data())
def test_mangled_text(name, data):
    _only_contactnet_errors(name, data.draw(_mangled(BASES[name])), data.draw(st.booleans()))


def test_mangled_text_before_compression():
    @FAST
    @given(data=st.data())
    def run(data):
        text = data.draw(_mangled(BASES["atoms.txt"]))
        _only_contactnet_errors("atoms.txt.gz", gzip.compress(text), data.draw(st.booleans()))
    run()


@pytest.mark.parametrize("name", ["atoms_5.vtk", "pairs_5.vtk", "pairs_5.vtp", "atoms_5.vtu", "pairs_5.vtk.gz",
                                  "pairs_5.vtp.gz"])
@SLOWER
@given(data=st.data())
def test_mangled_vtk(name, data):
    _only_contactnet_errors(name, data.draw(_mangled(BASES[name])), data.draw(st.booleans()))


# ---------------------------------------------------------------- sniffing, gzip above all

GZ_BASES = ["atoms.txt.gz", "pairs_5.vtk.gz", "pairs_5.vtp.gz"]


@st.composite
def _mangled_start(draw, data: bytes) -> bytes:
    """Damage within the first 64 bytes: the gzip header and the first deflate block, where a
    corrupt file used to escape as a zlib or EOF traceback."""
    rng = random.Random(draw(st.integers(0, 2**32 - 1)))
    data = bytearray(data)
    for _ in range(draw(st.integers(1, 4))):
        if not data:
            break
        at = rng.randrange(min(64, len(data)))
        if draw(st.booleans()):
            data[at] = draw(st.integers(0, 255))
        else:
            del data[at:]
    return bytes(data)


def _sniff_only_contactnet_errors(name: str, data: bytes) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / name
        path.write_bytes(data)
        hidden = Path(folder) / name.replace(".gz", "")   # the same bytes under a plain name
        hidden.write_bytes(data)
        for target in (path, hidden):
            try:
                kind = kind_of(target)
            except ContactnetError:
                continue
            assert kind in (ATOMS, CONTACTS)
            try:
                names_compute_columns(target) if kind == CONTACTS else None
            except ContactnetError:
                pass


@pytest.mark.parametrize("name", GZ_BASES)
@FAST
@given(data=st.data())
def test_gz_damaged_near_its_start_is_sniffed_or_refused(name, data):
    _sniff_only_contactnet_errors(name, data.draw(_mangled_start(BASES[name])))


@pytest.mark.parametrize("name", sorted(BASES))
@SLOWER
@given(data=st.data())
def test_sniffing_mangled_files_gives_a_kind_or_a_project_error(name, data):
    _sniff_only_contactnet_errors(name, data.draw(_mangled(BASES[name])))


def test_sniffed_kinds_of_the_bases():
    # without this, sniffers that refuse everything would pass the fuzzers above
    for name, data in BASES.items():
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / name
            path.write_bytes(data)
            assert kind_of(path) == (ATOMS if "atoms" in name else CONTACTS)
            hidden = Path(folder) / ("x" + name.replace(".gz", ""))
            hidden.write_bytes(data)
            if not name.endswith(".vtu"):  # meshio reads .vtu by path; that and .vtu.gz are refused
                assert kind_of(hidden) == kind_of(path)
