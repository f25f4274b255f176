"""Direct collocation of the nominal: transcription, modes, solvers."""
