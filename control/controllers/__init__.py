"""Selectable controllers of the loop (`agorp run --controller NAME`)."""

from control.controllers.base import Controller, ControllerOutput
from control.controllers.nominal import NominalController

CONTROLLERS = {"nominal": NominalController}

__all__ = ["CONTROLLERS", "Controller", "ControllerOutput", "NominalController"]
