"""The paper's published results, for comparison (Table 5, ISE / ISCI)."""
from __future__ import annotations

SCENARIOS = ('nominal', 'parameter_uncertainty', 'payload', 'wind')
CONTROLLERS = ('fuzzy_pid', 'ipd', 'fipd')
CONTROLLER_TITLES = {'fuzzy_pid': 'Fuzzy PID', 'ipd': 'iPD', 'fipd': 'FiPD'}
SCENARIO_TITLES = {'nominal': 'nominal', 'parameter_uncertainty': 'parameter uncertainty',
                   'payload': 'payload', 'wind': 'wind'}

# (scenario, controller) -> (ISE m^2 s, ISCI N^2 s), Table 5.
TABLE_5 = {
    ('nominal', 'fuzzy_pid'): (0.7969, 2383.0),
    ('nominal', 'ipd'): (0.3616, 2031.0),
    ('nominal', 'fipd'): (0.2653, 2025.0),
    ('parameter_uncertainty', 'fuzzy_pid'): (1.0318, 4853.0),
    ('parameter_uncertainty', 'ipd'): (0.3321, 4210.0),
    ('parameter_uncertainty', 'fipd'): (0.2475, 4140.0),
    ('payload', 'fuzzy_pid'): (1.0066, 4727.0),
    ('payload', 'ipd'): (0.3955, 4118.0),
    ('payload', 'fipd'): (0.2660, 4040.0),
    ('wind', 'fuzzy_pid'): (1.8811, 2375.0),
    ('wind', 'ipd'): (0.5410, 2039.0),
    ('wind', 'fipd'): (0.3517, 2024.0),
}
