//! The onboard planner process: talks to the flight controller over iceoryx2 (to come).
