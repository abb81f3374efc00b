"""The dhis model as a function: parameters, one evaluation, statuses."""

import numpy as np

import dhis

# Every parameter a model, a study or --set accepts, with unit, default and valid range.
params = dhis.params().to_pandas().set_index("name")
print(params.loc["hydraulics.p0_mpa", ["unit", "default", "min", "max"]].to_dict())

# S-III (DHIS) handling as a function of precharge pressure and front area difference.
model = dhis.Model("S-III", names=["hydraulics.p0_mpa", "hydraulics.delta_a_f_cm2"])
X = np.array([[1.0, 4.0], [2.0, 7.0], [3.5, 12.0]])
Y = model.evaluate(X)  # (3, 8) float64, the numbers `dhis run` writes for these points
for x, roll in zip(X, Y[:, model.outputs.index("roll_amplitude_deg")]):
    print(f"p0 = {x[0]} MPa, dAf = {x[1]} cm2: roll amplitude {roll:.4f} deg")

# With check=False a row outside the valid ranges is a failed run: NaN, with its reason.
e = model.evaluate([[2.0, 7.0], [12.0, 7.0]], check=False, return_status=True)
print(e.status, e.message[1])

# Ride comfort at 50 and 80 km/h in the paper's three modes: 3 modes x 1 output per row.
ride = dhis.Model("S-II", "ride", outputs=["sigma_aw_m_s2"], names=["speed_kmh"])
print(ride.output_names)
print(ride.evaluate([[50.0], [80.0]]))
