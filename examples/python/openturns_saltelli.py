"""OpenTURNS drives dhis.Model through a Saltelli study of the S-III roll amplitude."""

import numpy as np
import openturns as ot

import dhis

model = dhis.Model(
    "S-III", names=["hydraulics.p0_mpa", "hydraulics.delta_a_f_cm2"], outputs=["roll_amplitude_deg"]
)
f = ot.PythonFunction(2, 1, func_sample=model.evaluate)  # the whole sample in one parallel call
ot.RandomGenerator.SetSeed(1)
dist = ot.JointDistribution([ot.Uniform(0.0, 4.0), ot.Uniform(1.0, 13.0)])
X = ot.SobolIndicesExperiment(dist, 512).generate()  # 512 x (2 + 2) = 2048 runs
algo = ot.MartinezSensitivityAlgorithm(X, f(X), 512)
print("S1", np.round(np.array(algo.getFirstOrderIndices(0)), 3))
print("ST", np.round(np.array(algo.getTotalOrderIndices(0)), 3))
