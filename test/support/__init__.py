"""Support of the cross-package tests: an isolated ROS domain per test process and the
processes it starts (`support.rosproc`), a running system per test module (`support.e2e`)."""
