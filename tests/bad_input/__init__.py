"""The bad-input catalogue (issue 10), a package: its conftest then shadows no other."""
