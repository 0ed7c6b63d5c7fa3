"""Laboratory analysis around the headform model (not bundled into the FMU): measured-data
readers and writers (CSV, ISO-MME), ISO/TS 18571 rating, effects, the measured-data loop,
calibration, identification, the seed paper's tables and its test protocols."""
