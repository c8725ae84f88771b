//! SUMO bridge: not built yet (see the SUMO bridge issue).
