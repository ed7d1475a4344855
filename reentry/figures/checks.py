"""Every figure's check function, by the lecture's figure number, in its order."""

from __future__ import annotations

from reentry.figures import deceleration, heating, navigation, paths, speeds, utia

CHECKS = {
    "1": speeds.fig1,
    "7": deceleration.fig7,
    "8": speeds.fig8,
    "9": paths.fig9,
    "10": deceleration.fig10,
    "11": paths.fig11,
    "12": paths.fig12,
    "13": paths.fig13,
    "14": paths.fig14,
    "15": paths.fig15,
    "17": heating.fig17,
    "20": navigation.fig20,
    "22": navigation.fig22,
    "24": utia.fig24,
    "25": utia.fig25,
    "26": utia.fig26,
    "27": utia.fig27,
}
