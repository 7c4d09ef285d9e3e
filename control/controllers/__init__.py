"""Selectable controllers of the loop (`agorp run --controller NAME`)."""

from control.controllers.base import Controller, ControllerOutput
from control.controllers.nominal import NominalController
from control.controllers.safe import SafeController
from control.controllers.ssm_stop import SsmStopController

CONTROLLERS = {"safe": SafeController, "ssm-stop": SsmStopController, "nominal": NominalController}

__all__ = [
    "CONTROLLERS",
    "Controller",
    "ControllerOutput",
    "NominalController",
    "SafeController",
    "SsmStopController",
]
