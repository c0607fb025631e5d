"""Simulated KUKA LWR 4+ for the SAIP controller: robot model and MuJoCo plant."""
