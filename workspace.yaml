load_from:
  - python_module:
      module_name: vehicle_assets.definitions
      working_directory: .
      # the name `vehicle-assets rebuild` gives its runs' origin (orchestration.jobs.LOCATION_NAME)
      location_name: vehicle_assets.definitions
