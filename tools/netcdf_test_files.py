#!/usr/bin/python3
"""The NetCDF test files of crates/cumulo/tests/weather/ (docs/DATA.md), written by netCDF4-python
(Debian's python3-netcdf4, on /usr/bin/python3) so that cumulo's reader is checked against
files the real tool wrote, not its own:

- front-classic.nc and front-nc4.nc: ERA5's names and layout (cc, the fraction of cloud cover,
  over time x level x latitude x longitude; latitude from north to south), a front over 16 x 8
  points: cloud fraction 0.1 on the west half, 0.8 on the east, on one level of three.
- overlap.nc: one column pair for the overlap of layers: west, 0.3 and 0.5 on adjacent levels
  (maximum overlap: 0.5); east, 0.3 and 0.5 with a clear level between (random: 0.65).
- nan.nc: the front with one value not a number.
- depth.nc: clouds of two depths over 16 x 8 points on seven pressure levels (300 to 925
  hPa): the west half cloudy (0.6) at 925 hPa alone, a shallow sheet; the east half at 850 to
  400 hPa, a deep tower; with ERA5's specific cloud liquid water (clwc), 1e-4 kg/kg in the
  west's cloud and 2e-4 in the east's.
- projected.nc: the front on a projected grid, as regional models write it (CF conventions):
  cc over level x y x, y and x in kilometres (standard names projection_y_coordinate and
  projection_x_coordinate, 2.5 km apart), a Lambert conformal conic grid mapping, and 2D
  latitude and longitude beside them (auxiliary coordinates, not the grid's axes); its two
  northernmost rows of the east at 0.3.
- tcc-front.nc: the front as ERA5's single-level total cloud cover (tcc, no levels).
- lat-lon.nc: the front over dimensions named lat, lon and plev (pascals), latitudes from south
  to north, as many models and tools write it: told apart by their units alone.
- era5-packed.nc: as the Climate Data Store wrote ERA5 before 2024 (NETCDF3_64BIT_OFFSET, cc and
  clwc packed as shorts with scale_factor and add_offset, _FillValue and missing_value -32767),
  on a global grid of 5 degrees (longitudes 0 to 355, latitudes 90 to -90) and three levels:
  a front across the prime meridian, cc 0.1 from 340 to 355 degrees east and 0.8 from 0 to 20
  at 700 hPa, 1000 hPa missing (below the ground) over the front's eastern part.
- era5-cds.nc: as the Climate Data Store writes ERA5 since 2024 (NETCDF4, zlib-compressed
  float32, dimensions valid_time and pressure_level listed from the ground up, _FillValue NaN):
  depth.nc's two depths, 300 hPa over the west missing (NaN, the declared fill value).

    /usr/bin/python3 tools/netcdf_test_files.py
"""

from pathlib import Path

import netCDF4
import numpy as np

OUT = Path(__file__).resolve().parent.parent / "crates/cumulo/tests/weather"


def axis(d, name, dtype, dims, units, values, **attributes):
    """A coordinate variable of `d`: its units, then `attributes`, then its values."""
    var = d.createVariable(name, dtype, dims)
    var.units = units
    for key, value in attributes.items():
        setattr(var, key, value)
    var[:] = values
    return var


def era5_like(name, fmt, cc, levels, clwc=None):
    d = netCDF4.Dataset(OUT / name, "w", format=fmt)
    _, nlev, nlat, nlon = cc.shape
    d.createDimension("time", 1)
    d.createDimension("level", nlev)
    d.createDimension("latitude", nlat)
    d.createDimension("longitude", nlon)
    lat = d.createVariable("latitude", "f4", ("latitude",))
    lat.units = "degrees_north"
    lon = d.createVariable("longitude", "f4", ("longitude",))
    lon.units = "degrees_east"
    lev = d.createVariable("level", "i4", ("level",))
    lev.units = "millibars"
    var = d.createVariable("cc", "f4", ("time", "level", "latitude", "longitude"))
    var.units = "(0 - 1)"
    var.long_name = "Fraction of cloud cover"
    lat[:] = np.linspace(50.0, 43.0, nlat)
    lon[:] = np.linspace(-5.0, 10.0, nlon)
    lev[:] = levels
    var[:] = cc
    if clwc is not None:
        water = d.createVariable("clwc", "f4", ("time", "level", "latitude", "longitude"))
        water.units = "kg kg**-1"
        water.long_name = "Specific cloud liquid water content"
        water[:] = clwc
    d.close()


def projected(name, cc):
    d = netCDF4.Dataset(OUT / name, "w", format="NETCDF4")
    nlev, ny, nx = cc.shape
    d.createDimension("level", nlev)
    d.createDimension("y", ny)
    d.createDimension("x", nx)
    x = d.createVariable("x", "f8", ("x",))
    x.standard_name = "projection_x_coordinate"
    x.units = "km"
    y = d.createVariable("y", "f8", ("y",))
    y.standard_name = "projection_y_coordinate"
    y.units = "km"
    x[:] = -20.0 + 2.5 * np.arange(nx)
    y[:] = 100.0 + 2.5 * np.arange(ny)
    mapping = d.createVariable("lambert_conformal_conic", "i4")
    mapping.grid_mapping_name = "lambert_conformal_conic"
    mapping.standard_parallel = [45.0, 55.0]
    mapping.longitude_of_central_meridian = 10.0
    mapping.latitude_of_projection_origin = 50.0
    lat = d.createVariable("latitude", "f4", ("y", "x"))
    lat.units = "degrees_north"
    lon = d.createVariable("longitude", "f4", ("y", "x"))
    lon.units = "degrees_east"
    # Near enough for an auxiliary coordinate: 111 km a degree of latitude.
    xx, yy = np.meshgrid(np.asarray(x[:]), np.asarray(y[:]))
    lat[:] = 50.0 + yy / 111.0
    lon[:] = 10.0 + xx / (111.0 * np.cos(np.radians(50.0)))
    lev = d.createVariable("level", "i4", ("level",))
    lev.units = "millibars"
    lev[:] = [700, 850, 925][:nlev]
    var = d.createVariable("cc", "f4", ("level", "y", "x"))
    var.units = "(0 - 1)"
    var.long_name = "Fraction of cloud cover"
    var.grid_mapping = "lambert_conformal_conic"
    var.coordinates = "latitude longitude"
    var[:] = cc
    d.close()


def era5_packed(name):
    d = netCDF4.Dataset(OUT / name, "w", format="NETCDF3_64BIT_OFFSET")
    lats = np.arange(90.0, -90.1, -5.0)
    lons = np.arange(0.0, 360.0, 5.0)
    levels = [700, 850, 1000]
    d.createDimension("longitude", len(lons))
    d.createDimension("latitude", len(lats))
    d.createDimension("level", len(levels))
    d.createDimension("time", None)
    lon = d.createVariable("longitude", "f4", ("longitude",))
    lon.units = "degrees_east"
    lon.long_name = "longitude"
    lat = d.createVariable("latitude", "f4", ("latitude",))
    lat.units = "degrees_north"
    lat.long_name = "latitude"
    lev = d.createVariable("level", "i4", ("level",))
    lev.units = "millibars"
    lev.long_name = "pressure_level"
    time = d.createVariable("time", "i4", ("time",))
    time.units = "hours since 1900-01-01 00:00:00.0"
    time.calendar = "gregorian"
    lon[:] = lons
    lat[:] = lats
    lev[:] = levels
    time[:] = [1078500]
    cc = np.zeros((1, len(levels), len(lats), len(lons)))
    clwc = np.zeros_like(cc)
    west = (lons >= 340.0) & (lons <= 355.0)
    east = lons <= 20.0
    band = (lats <= 60.0) & (lats >= 30.0)
    cc[0, 0][np.ix_(band, west)] = 0.1
    cc[0, 0][np.ix_(band, east)] = 0.8
    clwc[0, 0][np.ix_(band, east)] = 0.8 * 2e-4
    missing = np.zeros(cc.shape, bool)
    missing[0, 2][np.ix_(band, east)] = True  # below the ground: no value
    for short_name, long_name, units, values in [
        ("cc", "Fraction of cloud cover", "(0 - 1)", cc),
        ("clwc", "Specific cloud liquid water content", "kg kg**-1", clwc),
    ]:
        var = d.createVariable(
            short_name, "i2", ("time", "level", "latitude", "longitude"), fill_value=-32767
        )
        var.missing_value = np.int16(-32767)
        var.units = units
        var.long_name = long_name
        # The CDS's packing: the values' range over the shorts' (-32766 to 32767, a step
        # spare so that rounding cannot overflow).
        low, high = float(values.min()), float(values.max())
        var.scale_factor = (high - low) / (2**16 - 4)
        var.add_offset = low + 32766 * var.scale_factor
        var.set_auto_maskandscale(True)
        var[:] = np.ma.masked_array(values, mask=missing)
    d.close()


def era5_cds(name, depth, water, levels):
    d = netCDF4.Dataset(OUT / name, "w", format="NETCDF4")
    _, nlev, nlat, nlon = depth.shape
    d.createDimension("valid_time", 1)
    d.createDimension("pressure_level", nlev)
    d.createDimension("latitude", nlat)
    d.createDimension("longitude", nlon)
    axis(d, "valid_time", "i8", ("valid_time",), "seconds since 1970-01-01", [1700000000],
         standard_name="time")
    # The CDS lists the levels from the ground up (1000 hPa first), depth.nc from the top down.
    axis(d, "pressure_level", "f8", ("pressure_level",), "hPa", levels[::-1],
         standard_name="air_pressure")
    axis(d, "latitude", "f8", ("latitude",), "degrees_north", np.linspace(50.0, 43.0, nlat),
         standard_name="latitude")
    axis(d, "longitude", "f8", ("longitude",), "degrees_east", np.linspace(-5.0, 10.0, nlon),
         standard_name="longitude")
    dims = ("valid_time", "pressure_level", "latitude", "longitude")
    for short_name, units, values in [("cc", "(0 - 1)", depth), ("clwc", "kg kg**-1", water)]:
        var = d.createVariable(short_name, "f4", dims, zlib=True, complevel=1, fill_value=np.nan)
        var.units = units
        ground_up = values[:, ::-1].copy()
        # No value at 300 hPa (the last level) over the west: the fill value, NaN.
        ground_up[0, -1, :, : nlon // 2] = np.nan
        var[:] = ground_up
    d.close()


def lat_lon(name, cc):
    """The front as many models and tools write it: dimensions lat and lon (not ERA5's names),
    told apart only by their units."""
    d = netCDF4.Dataset(OUT / name, "w", format="NETCDF4")
    _, nlev, nlat, nlon = cc.shape
    d.createDimension("time", 1)
    d.createDimension("plev", nlev)
    d.createDimension("lat", nlat)
    d.createDimension("lon", nlon)
    # South to north, as CMIP writes it.
    axis(d, "lat", "f8", ("lat",), "degrees_north", np.linspace(43.0, 50.0, nlat))
    axis(d, "lon", "f8", ("lon",), "degrees_east", np.linspace(-5.0, 10.0, nlon))
    axis(d, "plev", "f8", ("plev",), "Pa", [70000.0, 85000.0, 92500.0][:nlev])
    var = d.createVariable("cc", "f4", ("time", "plev", "lat", "lon"))
    var.units = "1"
    var[:] = cc[:, :, ::-1, :]
    d.close()


def total_cover(name, tcc):
    """ERA5's single-level total cloud cover (tcc over time x latitude x longitude): no levels,
    so no kinds, heights or bases."""
    d = netCDF4.Dataset(OUT / name, "w", format="NETCDF4")
    _, nlat, nlon = tcc.shape
    d.createDimension("time", 1)
    d.createDimension("latitude", nlat)
    d.createDimension("longitude", nlon)
    axis(d, "latitude", "f4", ("latitude",), "degrees_north", np.linspace(50.0, 43.0, nlat))
    axis(d, "longitude", "f4", ("longitude",), "degrees_east", np.linspace(-5.0, 10.0, nlon))
    var = d.createVariable("tcc", "f4", ("time", "latitude", "longitude"))
    var.units = "(0 - 1)"
    var.long_name = "Total cloud cover"
    var[:] = tcc
    d.close()


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    front = np.zeros((1, 3, 8, 16), np.float32)
    front[0, 1, :, :8] = 0.1
    front[0, 1, :, 8:] = 0.8
    era5_like("front-classic.nc", "NETCDF3_CLASSIC", front, [700, 850, 925])
    era5_like("front-nc4.nc", "NETCDF4", front, [700, 850, 925])
    overlap = np.zeros((1, 4, 2, 2), np.float32)
    overlap[0, 1, :, 0] = 0.3  # west: two adjacent cloudy levels
    overlap[0, 2, :, 0] = 0.5
    overlap[0, 0, :, 1] = 0.3  # east: a clear level between them
    overlap[0, 2, :, 1] = 0.5
    era5_like("overlap.nc", "NETCDF4", overlap, [600, 700, 850, 925])
    bad = front.copy()
    bad[0, 1, 3, 5] = np.nan
    era5_like("nan.nc", "NETCDF4", bad, [700, 850, 925])
    levels = [300, 400, 500, 600, 700, 850, 925]
    depth = np.zeros((1, len(levels), 8, 16), np.float32)
    depth[0, 6, :, :8] = 0.6
    depth[0, 1:6, :, 8:] = 0.6
    # Liquid water, the grid's mean (ERA5's): in cloud 1e-4 kg/kg in the west, 2e-4 in the east.
    water = np.zeros_like(depth)
    water[0, 6, :, :8] = 0.6 * 1e-4
    water[0, 1:6, :, 8:] = 0.6 * 2e-4
    era5_like("depth.nc", "NETCDF4", depth, levels, clwc=water)
    # The front on a projected grid, its two northernmost rows of the east at 0.3: y runs south
    # to north here (ERA5's latitude north to south), so they are the file's last rows and the
    # map's first.
    north = front[0].copy()
    north[1, -2:, 8:] = 0.3
    projected("projected.nc", north)
    lat_lon("lat-lon.nc", front)
    total_cover("tcc-front.nc", front[:, 1])
    era5_packed("era5-packed.nc")
    era5_cds("era5-cds.nc", depth, water, levels)


if __name__ == "__main__":
    main()
