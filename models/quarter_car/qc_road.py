"""Quarter-car road unit: x_r(t) of eqs. (4), (6) (Zhu & Liang); sine, smooth step or single bump."""

from cosim_units.datafiles import quarter_car
from cosim_units.mechanics import RoadProfile


class QuarterCarRoad(RoadProfile):
    """Road displacement under the quarter-car tire; SI units."""

    amplitude_default = quarter_car("A")  # data/quarter-car.json
    frequency_default = quarter_car("f")
