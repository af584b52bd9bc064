"""Tests of :mod:`imu_ipp_ros.ros.msgs`, one module per message family.

A package (unlike the other test folders), so that ``test_imu.py`` here and
``test/core/estimation/test_imu.py`` import as different modules under pytest's default
(``prepend``) import mode.
"""
