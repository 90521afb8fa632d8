"""Ground-station tools for the MPC SITL quadcopter.

Only the standard library is imported here, so that ``mission_grpc.py`` can use
:mod:`mpc_gcs.missions` from a venv that holds nothing but the classic ``mavsdk<4``.
"""
