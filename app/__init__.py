"""The application: mission runner, launcher, service table and the ``sge`` command line."""
