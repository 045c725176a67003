"""A vehicle conformance check: your bridge (a --vehicle name, entry point or command) alone
against the vehicle-bridge contract."""


def test_the_sim_vehicle_conforms(vehicle_check):
    report = vehicle_check("sim")      # started alone in a private domain, checked, stopped
    assert report.passed, report.format()
