"""An importer of pogc's FMUs that takes FMI 2.0's suggested absolute tolerance (bench/fmu_me.py, tests/test_fmu.py).

FMI 2.0 suggests that an importer take a state's absolute tolerance as nominal * tolerance * 0.01;
fmpy takes nominal * tolerance.  The instance made here reports the FMU's nominals times 0.01 to fmpy's
CVode, so that the same FMU runs under FMI's rule.
"""

from __future__ import annotations

from fmpy import extract, read_model_description
from fmpy.simulation import instantiate_fmu


def with_fmi_absolute_tolerance(path, scratch):
    """A Model Exchange instance of the FMU at `path` (unpacked in `scratch`), for `simulate_fmu(...,
    fmu_instance=)`; the caller frees it (`freeInstance`)."""
    instance = instantiate_fmu(extract(str(path), unzipdir=str(scratch)), read_model_description(str(path)),
                               "ModelExchange")
    reported = instance.getNominalsOfContinuousStates

    def scaled(nominals, count):
        status = reported(nominals, count)
        for k in range(count):
            nominals[k] *= 0.01
        return status
    instance.getNominalsOfContinuousStates = scaled
    return instance
