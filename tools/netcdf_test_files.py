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

    /usr/bin/python3 tools/netcdf_test_files.py
"""

from pathlib import Path

import netCDF4
import numpy as np

OUT = Path(__file__).resolve().parent.parent / "crates/cumulo/tests/weather"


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


if __name__ == "__main__":
    main()
