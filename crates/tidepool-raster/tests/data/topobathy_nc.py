# matplotlib's topobathy.npz (topography and bathymetry of the Salish Sea and the Pacific off
# Vancouver Island, on a spherical Mercator grid of 120 x 91 pixels, in the matplotlib wheel
# named by TIDEPOOL_TEST_MPL_WHEEL) written by netCDF4 as a CF NetCDF, topobathy.nc, with
# its Mercator grid_mapping; and points.txt, three pixels' lon, lat and value. Run in the
# folder to write to. Read by the raster tests, the pilot tests and docs/results/issue26.
import io, os, zipfile, numpy as np, netCDF4
z = zipfile.ZipFile(os.environ['TIDEPOOL_TEST_MPL_WHEEL'])
d = np.load(io.BytesIO(z.read('matplotlib/mpl-data/sample_data/topobathy.npz')))
topo = d['topo']; lon = d['longitude'].astype('f8') - 360.0; lat = d['latitude'].astype('f8')
R = 6378137.0
x = R * np.radians(lon); y = R * np.log(np.tan(np.pi / 4 + np.radians(lat) / 2))
# Evenly spaced as the grid is (the stored latitudes are float32).
x = x[0] + (x[-1] - x[0]) * np.arange(len(x)) / (len(x) - 1)
y = y[0] + (y[-1] - y[0]) * np.arange(len(y)) / (len(y) - 1)
ds = netCDF4.Dataset('topobathy.nc', 'w'); ds.Conventions = 'CF-1.8'
ds.createDimension('y', len(y)); ds.createDimension('x', len(x))
vx = ds.createVariable('x', 'f8', ('x',)); vx.standard_name = 'projection_x_coordinate'; vx.units = 'm'; vx[:] = x
vy = ds.createVariable('y', 'f8', ('y',)); vy.standard_name = 'projection_y_coordinate'; vy.units = 'm'; vy[:] = y
gm = ds.createVariable('mercator', 'i4'); gm.grid_mapping_name = 'mercator'
gm.longitude_of_projection_origin = 0.0; gm.standard_parallel = 0.0
gm.false_easting = 0.0; gm.false_northing = 0.0; gm.semi_major_axis = R; gm.semi_minor_axis = R
v = ds.createVariable('topo', 'f4', ('y', 'x')); v.units = 'm'; v.grid_mapping = 'mercator'; v[:] = topo
ds.close()
np.savetxt('points.txt', [[lon[j], lat[i], topo[i, j]] for i, j in [(2, 3), (10, 20), (15, 8)]])
