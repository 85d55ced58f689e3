//! 6-DoF input for the console: the haptic device trait and its implementations.
