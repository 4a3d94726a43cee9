"""The packed rows: offsets from one declaration, a strict packer, and rows read by name."""

from __future__ import annotations

import numpy as np
import pytest

from renderer import layout as L


@pytest.mark.parametrize("layout", L.LAYOUTS, ids=lambda lay: lay.prefix)
def test_fields_tile_the_row_without_gaps_or_overlaps(layout):
    at = 0
    for f in layout.fields:
        assert layout.offsets[f.name] == at
        assert getattr(L, f"{layout.prefix}_{f.name.upper()}") == at
        at += f.width
    assert at == layout.size <= layout.stride == getattr(L, f"{layout.prefix}_STRIDE")


@pytest.mark.parametrize("layout", L.LAYOUTS, ids=lambda lay: lay.prefix)
def test_defaults_round_trip_through_pack_and_unpack(layout):
    row = layout.defaults()
    assert row.shape == (layout.stride,) and row.dtype == layout.dtype
    fields = layout.unpack(row)
    assert list(fields) == [f.name for f in layout.fields]
    np.testing.assert_array_equal(layout.pack(**fields), row)


def test_pack_rejects_a_missing_and_an_unknown_name():
    values = L.LIGHT.unpack(L.LIGHT.defaults())
    del values["shadows"]
    with pytest.raises(TypeError, match="LIGHT row: missing shadows"):
        L.LIGHT.pack(**values)
    with pytest.raises(TypeError, match="unknown colour"):
        L.LIGHT.defaults(colour=(1, 0, 0))


def test_values_are_checked_against_their_kind():
    with pytest.raises(ValueError, match="MAT row: base_color: expected 3 value"):
        L.MATERIAL.defaults(base_color=(1, 0))
    with pytest.raises(ValueError, match="NOISE row: kind: expected one of"):
        L.NOISE.defaults(kind="plaid")
    with pytest.raises(ValueError, match="octaves: expected a whole number"):
        L.NOISE.defaults(octaves=2.5)
    with pytest.raises(ValueError, match="at most 7 value"):
        L.TOON.defaults(thresholds=np.linspace(0.1, 0.9, 8))


def test_enums_take_names_or_codes_and_store_codes():
    a = L.SHADOW.defaults(pcf="poisson")
    b = L.SHADOW.defaults(pcf=L.PCF_POISSON)
    np.testing.assert_array_equal(a, b)
    assert a[L.SHADOW_PCF] == 3
    assert L.MATERIAL.defaults(normal_green="directx")[L.MAT_NORMAL_GREEN] == -1.0
    with pytest.raises(ValueError, match="expected a code"):
        L.SHADOW.defaults(pcf=7)


def test_ragged_vectors_pad_with_zeros_and_flags_are_ones():
    row = L.TOON.defaults(thresholds=(0.5,), tones=(0.2, 1.0), outline=False, specular=True)
    t = L.TOON_THRESHOLDS
    assert list(row[t : t + 3]) == [0.5, 0.0, 0.0]
    assert row[L.TOON_OUTLINE] == 0.0 and row[L.TOON_SPECULAR] == 1.0


def test_int_rows_and_a_stride_with_padding():
    assert L.FLAGS.defaults().dtype == np.int32 and L.N_FLAGS == len(L.FLAGS.fields)
    assert L.TEXTURE.defaults().dtype == np.int64
    assert L.MAT_STRIDE == 32 > L.MATERIAL.size


def test_a_name_declared_twice_or_a_short_stride_is_an_error():
    with pytest.raises(ValueError, match="declared twice"):
        L.Layout("X", [L.Field("a", 0.0), L.Field("a", 1.0)])
    with pytest.raises(ValueError, match="stride 1 < 2"):
        L.Layout("X", [L.Field("a", 0.0), L.Field("b", 1.0)], stride=1)
