"""SGE runtime: the bus, the service runtime, the launcher and the ``sge`` command."""
