"""Systems built on the generic core: each ``cosim/systems/<system>/`` holds a system's scenario files,
parameter defaults, monolithic reference and reports. The core never imports a system."""
