"""The control laws, as the paper writes them: the fuzzy gain scheduler, the model-free
estimators and their stability margin, iPD / FiPD / Fuzzy PID, the attitude PIDs, the
mixer, the failsafe, and the registry and factory of controllers (plugins included).

Imports: ``params``, ``model``, numpy, scipy, numba. No ROS.
"""
