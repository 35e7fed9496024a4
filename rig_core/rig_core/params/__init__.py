"""Typed, validated parameters of the emulated rig.

Values live in YAML (``config/rig.yaml`` holds every default, scenarios and user
files override them); this package only knows their names, units, meaning and the
checks they must pass. Every error names the key, the value and the unit.

- fields:   the validation engine of every configuration file (these parameters,
            the nodes' settings, the DAQ bridge's hardware file)
- schema:   every key with its unit, check and source, in typed sections; building a
            validated RigParams from flat values, and the checks across keys
- files:    the YAML forms: config/rig.yaml, scenario and user files, --set
- ros_form: the form a ROS 2 parameter can hold, and a params file of a RigParams
"""

from rig_core.params import fields
from rig_core.params.schema import (ActuatorParams, BIT_SPEED_SOURCES, BitParams, CALIBRATED,
                                    CONTROLLER_MODES, ControllerParams, DECODINGS,
                                    DELAY_SAMPLE_TOLERANCE, LimitsParams, MESSAGE_DIGITS, NUMERICS,
                                    OPTIONAL_CHECKS, ObserverParams, PAPER, ParameterError,
                                    PlantParams, RK4_RAY_BISECTIONS, RK4_RAY_SEARCH, RigParams,
                                    RunParams, SAME_AS_PLANT, SECTIONS, SENSOR_MODELS, SPEC,
                                    SensorParams, apply_overrides, calibrated_keys, describe,
                                    from_flat)
from rig_core.params.files import (config_dir, default_flat, flatten, from_text, load,
                                   package_config, parse_set, read_yaml, read_yaml_overrides,
                                   ros_param_groups, yaml_problem)
from rig_core.params.ros_form import (ROS_NO_LIMIT, ROS_NULL, from_ros_value, ros_parameter_file,
                                      to_ros_value)
