//! Simulated ambulance hardware. It grows with the ambulance issue (bodies, cameras) and the
//! robot-loop issue (arm dynamics, tissue contact, force sensor); for now the arm holds its
//! home pose and reports a state a real driver would report.

mod arm;

pub use arm::SimArm;
