"""Tests for kiterunner.geo: frames, pixel/local/UTM/WGS84 conversions and GeoTIFF I/O."""

from __future__ import annotations

import numpy as np
import pytest
import rasterio
from affine import Affine
from rasterio.crs import CRS
from rasterio.windows import Window

from kiterunner.errors import ConfigError, GeoTiffError
from kiterunner.geo import GeoFrame, GeoRaster, open_geotiff_info, read_geotiff, write_geotiff

ORIGINS = [
    (48.137, 11.575),  # Munich, zone 32N
    (-34.60, -58.38),  # Buenos Aires, zone 21S
    (-33.87, 151.21),  # Sydney, zone 56S
    (51.5, 11.9995),  # frame straddles the 32/33 boundary at lon 12
    (0.0005, -0.0005),  # equator / prime meridian corner
    (64.0, -21.9),  # Reykjavik, high latitude
]


@pytest.mark.parametrize(("lat", "lon", "epsg"), [
    (48.137, 11.575, 32632),
    (-34.60, -58.38, 32721),
    (-33.87, 151.21, 32756),
    (40.0, 12.0, 32633),  # exactly on a boundary: the eastern zone
    (40.0, 11.9999, 32632),
    (10.0, -180.0, 32601),
    (10.0, 180.0, 32660),
])
def test_utm_epsg(lat: float, lon: float, epsg: int) -> None:
    frame = GeoFrame(origin_lat=lat, origin_lon=lon)
    assert frame.utm_epsg == epsg
    assert frame.crs == CRS.from_epsg(epsg)


@pytest.mark.parametrize(("lat", "lon"), ORIGINS)
def test_round_trip_pixel_local_utm_wgs84(lat: float, lon: float) -> None:
    frame = GeoFrame(origin_lat=lat, origin_lon=lon, width_m=300.0, height_m=150.0)
    rng = np.random.default_rng(1234)
    x = rng.uniform(-20.0, frame.width_m + 20.0, size=200)
    y = rng.uniform(-20.0, frame.height_m + 20.0, size=200)
    res = 0.05

    col, row = frame.local_to_pixel(x, y, res)
    x1, y1 = frame.pixel_to_local(col, row, res)
    np.testing.assert_allclose(x1, x, atol=1e-9)
    np.testing.assert_allclose(y1, y, atol=1e-9)

    e, n = frame.local_to_utm(x, y)
    x2, y2 = frame.utm_to_local(e, n)
    np.testing.assert_allclose(x2, x, atol=1e-6)
    np.testing.assert_allclose(y2, y, atol=1e-6)

    la, lo = frame.local_to_wgs84(x, y)
    assert np.all(np.abs(la - lat) < 0.01) and np.all(np.abs(lo - lon) < 0.01)  # lat/lon order
    x3, y3 = frame.wgs84_to_local(la, lo)
    np.testing.assert_allclose(x3, x, atol=1e-6)
    np.testing.assert_allclose(y3, y, atol=1e-6)

    # Pixel -> UTM through the GeoTIFF transform agrees with the frame's own path.
    t = frame.transform(res)
    e4, n4 = t.c + t.a * col, t.f + t.e * row
    np.testing.assert_allclose(e4, e, atol=1e-6)
    np.testing.assert_allclose(n4, n, atol=1e-6)


@pytest.mark.parametrize(("lat", "lon"), ORIGINS)
def test_origin_maps_to_origin_latlon(lat: float, lon: float) -> None:
    frame = GeoFrame(origin_lat=lat, origin_lon=lon)
    la, lo = frame.local_to_wgs84(0.0, 0.0)
    assert abs(float(la) - lat) < 1e-7
    assert abs(float(lo) - lon) < 1e-7
    x, y = frame.wgs84_to_local(lat, lon)
    assert abs(float(x)) < 1e-6 and abs(float(y)) < 1e-6


def test_local_axes_point_east_and_north() -> None:
    frame = GeoFrame()
    lat_n, lon_n = frame.local_to_wgs84(0.0, 100.0)
    lat_e, lon_e = frame.local_to_wgs84(100.0, 0.0)
    assert lat_n > frame.origin_lat and abs(lon_n - frame.origin_lon) < 1e-4
    assert lon_e > frame.origin_lon and abs(lat_e - frame.origin_lat) < 1e-4


def test_transform_and_shape() -> None:
    frame = GeoFrame(width_m=200.0, height_m=120.0)
    e0, n0 = frame.origin_utm
    t = frame.transform(0.1)
    assert (t.c, t.f) == (e0, n0 + 120.0)
    assert (t.a, t.b, t.d, t.e) == (0.1, 0.0, 0.0, -0.1)
    assert frame.raster_shape(0.1) == (1200, 2000)
    assert frame.raster_shape(0.7) == (172, 286)
    col, row = frame.local_to_pixel(0.0, 0.0, 0.1)
    assert (float(col), float(row)) == (0.0, 1200.0)
    col, row = frame.local_to_pixel(0.05, 120.0 - 0.05, 0.1)
    assert float(col) == pytest.approx(0.5) and float(row) == pytest.approx(0.5)


def test_dict_round_trip() -> None:
    frame = GeoFrame(origin_lat=-34.6, origin_lon=-58.38, width_m=50.0, height_m=80.0)
    assert GeoFrame.from_dict(frame.to_dict()) == frame
    with pytest.raises(ConfigError):
        GeoFrame.from_dict({"width": 3.0})


@pytest.mark.parametrize("kwargs", [
    {"width_m": 0.0},
    {"height_m": -1.0},
    {"origin_lat": 89.0},
    {"origin_lat": -81.0},
    {"origin_lon": 181.0},
    {"origin_lat": float("nan")},
    {"width_m": "wide"},
])
def test_invalid_frame(kwargs: dict) -> None:
    with pytest.raises(ConfigError):
        GeoFrame(**kwargs)


def test_invalid_resolution() -> None:
    with pytest.raises(ConfigError):
        GeoFrame().transform(0.0)


def test_write_read_uint8_rgb(tmp_path) -> None:
    frame = GeoFrame(width_m=30.0, height_m=20.0)
    rows, cols = frame.raster_shape(0.1)
    rng = np.random.default_rng(0)
    data = rng.integers(0, 256, size=(3, rows, cols), dtype=np.uint8)
    out = write_geotiff(tmp_path / "sub" / "rgb.tif", data, frame.transform(0.1), frame.crs,
                        band_names=("red", "green", "blue"))
    assert out.exists()
    assert [p.name for p in out.parent.iterdir()] == ["rgb.tif"]  # no temp file left behind
    r = read_geotiff(out, bands=3)
    assert r.data.dtype == np.uint8
    np.testing.assert_array_equal(r.data, data)
    assert r.transform.almost_equals(frame.transform(0.1), precision=1e-9)
    assert r.crs == frame.crs
    assert r.band_names == ("red", "green", "blue")
    assert (r.bands, r.rows, r.cols) == (3, rows, cols)
    assert r.resolution_m == pytest.approx(0.1)
    assert r.image().shape == (rows, cols, 3)
    with rasterio.open(out) as src:
        assert [c.name for c in src.colorinterp] == ["red", "green", "blue"]
    bands, rr, cc, t, crs = open_geotiff_info(out)
    assert (bands, rr, cc) == (3, rows, cols) and crs == frame.crs and t == r.transform


def test_write_read_float32_single_band(tmp_path) -> None:
    frame = GeoFrame(origin_lat=-34.6, origin_lon=-58.38, width_m=40.0, height_m=30.0)
    rows, cols = frame.raster_shape(0.1)
    data = np.linspace(-5.0, 5.0, rows * cols, dtype=np.float32).reshape(rows, cols)
    out = write_geotiff(tmp_path / "dem.tif", data, frame.transform(0.1), frame.crs, nodata=-9999.0)
    r = read_geotiff(out, bands=(1,))
    assert r.data.dtype == np.float32 and r.data.shape == (1, rows, cols)
    np.testing.assert_array_equal(r.data[0], data)
    assert r.transform.almost_equals(frame.transform(0.1), precision=1e-9)
    assert r.crs == frame.crs
    assert r.nodata == -9999.0
    assert r.band_names is None


def test_overwrite_is_replaced(tmp_path) -> None:
    t = GeoFrame().transform(1.0)
    p = tmp_path / "a.tif"
    write_geotiff(p, np.zeros((4, 4), np.uint8), t, 32632)
    write_geotiff(p, np.ones((4, 4), np.uint8), t, 32632)
    np.testing.assert_array_equal(read_geotiff(p).data, 1)


def test_tiled_when_large(tmp_path) -> None:
    t = GeoFrame().transform(1.0)
    p = write_geotiff(tmp_path / "big.tif", np.zeros((300, 260), np.uint8), t, 32632)
    with rasterio.open(p) as src:
        assert src.block_shapes[0] == (256, 256)


def test_no_crs_refused(tmp_path) -> None:
    p = tmp_path / "nocrs.tif"
    with rasterio.open(p, "w", driver="GTiff", height=8, width=8, count=1, dtype="uint8",
                       transform=Affine(0.1, 0, 690000.0, 0, -0.1, 5334000.0)) as dst:
        dst.write(np.zeros((1, 8, 8), np.uint8))
    with pytest.raises(GeoTiffError, match="CRS"):
        read_geotiff(p)
    with pytest.raises(GeoTiffError, match="CRS"):
        open_geotiff_info(p)


def test_no_georeference_refused(tmp_path) -> None:
    p = tmp_path / "plain.tif"
    with pytest.warns(rasterio.errors.NotGeoreferencedWarning):
        with rasterio.open(p, "w", driver="GTiff", height=8, width=8, count=1, dtype="uint8",
                           crs="EPSG:32632") as dst:
            dst.write(np.zeros((1, 8, 8), np.uint8))
    with pytest.raises(GeoTiffError, match="georeference"):
        read_geotiff(p)


def test_wrong_band_count_refused(tmp_path) -> None:
    frame = GeoFrame()
    p = write_geotiff(tmp_path / "one.tif", np.zeros((5, 5), np.uint8), frame.transform(1.0), frame.crs)
    with pytest.raises(GeoTiffError, match=r"expected 3 band.*found 1"):
        read_geotiff(p, bands=3)
    with pytest.raises(GeoTiffError, match=r"3 or 4.*found 1"):
        read_geotiff(p, bands=(3, 4))


def test_missing_and_garbage_files(tmp_path) -> None:
    with pytest.raises(GeoTiffError, match="no such file"):
        read_geotiff(tmp_path / "nope.tif")
    junk = tmp_path / "junk.tif"
    junk.write_bytes(b"this is not a tiff")
    with pytest.raises(GeoTiffError, match="junk.tif"):
        read_geotiff(junk)


def test_windowed_read(tmp_path) -> None:
    frame = GeoFrame(width_m=10.0, height_m=8.0)
    rows, cols = frame.raster_shape(0.1)
    data = np.arange(2 * rows * cols, dtype=np.float32).reshape(2, rows, cols)
    p = write_geotiff(tmp_path / "w.tif", data, frame.transform(0.1), frame.crs)
    win = Window(col_off=13, row_off=7, width=20, height=11)
    r = read_geotiff(p, window=win)
    np.testing.assert_array_equal(r.data, data[:, 7:18, 13:33])
    full = frame.transform(0.1)
    assert r.transform.almost_equals(full @ Affine.translation(13, 7), precision=1e-9)
    # Pixel (0,0) of the window is pixel (13,7) of the whole raster.
    e, n = r.pixel_to_utm(0.5, 0.5)
    e_full, n_full = full.c + 13.5 * full.a, full.f + 7.5 * full.e
    assert float(e) == pytest.approx(e_full) and float(n) == pytest.approx(n_full)
    with pytest.raises(GeoTiffError, match="window"):
        read_geotiff(p, window=Window(90, 0, 20, 5))


@pytest.mark.parametrize(("lat", "lon"), ORIGINS[:3])
def test_raster_wgs84_agrees_with_frame(lat: float, lon: float) -> None:
    frame = GeoFrame(origin_lat=lat, origin_lon=lon, width_m=60.0, height_m=40.0)
    res = 0.2
    rows, cols = frame.raster_shape(res)
    raster = GeoRaster(np.zeros((1, rows, cols), np.uint8), frame.transform(res), frame.crs)
    rng = np.random.default_rng(7)
    x = rng.uniform(0, 60.0, 50)
    y = rng.uniform(0, 40.0, 50)
    la, lo = frame.local_to_wgs84(x, y)
    col, row = raster.wgs84_to_pixel(la, lo)
    col_f, row_f = frame.local_to_pixel(x, y, res)
    np.testing.assert_allclose(col, col_f, atol=1e-5)
    np.testing.assert_allclose(row, row_f, atol=1e-5)
    la2, lo2 = raster.pixel_to_wgs84(col, row)
    np.testing.assert_allclose(la2, la, atol=1e-9)
    np.testing.assert_allclose(lo2, lo, atol=1e-9)
    b = raster.bounds
    e0, n0 = frame.origin_utm
    assert b.left == pytest.approx(e0) and b.top == pytest.approx(n0 + 40.0)
    assert b.right == pytest.approx(e0 + 60.0) and b.bottom == pytest.approx(n0)


def test_geographic_raster_refused_for_wgs84() -> None:
    raster = GeoRaster(np.zeros((1, 4, 4), np.uint8), Affine(1e-5, 0, 11.0, 0, -1e-5, 48.0), CRS.from_epsg(4326))
    with pytest.raises(GeoTiffError, match="projected"):
        raster.wgs84_to_pixel(48.0, 11.0)


def test_non_square_or_rotated_resolution_refused() -> None:
    r = GeoRaster(np.zeros((2, 2), np.uint8), Affine(0.1, 0, 0, 0, -0.2, 0), CRS.from_epsg(32632))
    with pytest.raises(GeoTiffError, match="square"):
        _ = r.resolution_m
    r = GeoRaster(np.zeros((2, 2), np.uint8), Affine(0.1, 0.01, 0, 0, -0.1, 0), CRS.from_epsg(32632))
    with pytest.raises(GeoTiffError, match="rotated"):
        _ = r.resolution_m
