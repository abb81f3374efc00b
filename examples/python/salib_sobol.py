"""Sobol indices of the S-III handling metrics with SALib driving dhis.Model."""

from pathlib import Path

from SALib import ProblemSpec

import dhis

study = Path(__file__).resolve().parents[2] / "studies" / "gsa_handling.toml"

model = dhis.Model.from_study(study)  # S-III handling; names = the study's four factors
sp = (
    ProblemSpec(dhis.salib_problem(study, outputs=model.output_names))
    .sample_sobol(256, calc_second_order=False, seed=1)  # scrambled Sobol, seeded
    .evaluate(model.evaluate)  # 1536 runs on all cores
    .analyze_sobol(calc_second_order=False, seed=1)
)
total, first = sp.analysis["roll_amplitude_deg"].to_df()[:2]
print(first.join(total))  # S1 and ST of the roll amplitude, with their confidence

# SALib's sample with scramble=False and SALib's usual skip is the design of `dhis run`
# (kind = "sobol", n = 256), so these indices equal the ones dhis writes to sensitivity.parquet.
same = ProblemSpec(dhis.salib_problem(study)).sample_sobol(256, calc_second_order=False, scramble=False, skip_values=256)
same.evaluate(model.evaluate).analyze_sobol(calc_second_order=False, seed=1)
print(same.analysis["Y1"]["ST"])
