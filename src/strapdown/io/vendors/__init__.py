"""Readers for IMU vendors' export files; :mod:`strapdown.io.detect` picks one from the content.

Each module offers ``raw_sensors(path) -> list[RawSensor]`` (values in the file's
units, with the units the vendor's format fixes) and leaves validation, units,
time repair and the reference stream to :func:`strapdown.io.assemble.build`.
"""
