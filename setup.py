"""Install eha_ros: the electro-hydraulic actuator emulator."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'eha_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'bench']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/config/scenarios', glob('config/scenarios/*.yaml')),
        ('share/' + package_name + '/config/acceptance', glob('config/acceptance/*.yaml')),
        ('share/' + package_name + '/config/campaigns', glob('config/campaigns/*.yaml')),
        ('share/' + package_name + '/config/campaigns/specs',
         glob('config/campaigns/specs/*.yaml')),
        ('share/' + package_name + '/config/foxglove', glob('config/foxglove/*.json')),
        ('share/' + package_name + '/config/flight', glob('config/flight/*.yaml')),
        ('share/' + package_name + '/config/flight/scenarios',
         glob('config/flight/scenarios/*.yaml')),
    ],
    # The runtime without the ROS wheels (requirements.txt pins those; a ROS workspace
    # provides rclpy and the messages itself).
    install_requires=['setuptools', 'numpy', 'numba>=0.61,<0.69', 'PyYAML', 'mcap',
                      'zstandard', 'matplotlib', 'control'],
    # Each tool's own extras: pip install 'eha_ros[flight]', 'eha_ros[campaign]', 'eha_ros[live]'.
    extras_require={'test': ['pytest', 'pytest-xdist', 'pytest-timeout', 'mcap-ros2-support',
                             'rosbags', 'scipy', 'cma', 'progpy', 'flake8', 'websockets'],
                    # The aircraft loop (eha_flight, eha_fdm, eha_autopilot) only.
                    'flight': ['jsbsim==1.3.*'],
                    # The campaigns (eha_campaign) only.
                    'campaign': ['dask', 'distributed', 'pyarrow'],
                    # eha_identify's optimisers and the ProgPy model (eha_node and eha_demo
                    # never import them).
                    'health': ['scipy', 'cma', 'progpy'],
                    # The live view (eha_live) only.
                    'live': ['foxglove-sdk>=0.30']},
    zip_safe=True,
    maintainer='eha_ros developers',
    maintainer_email='eha_ros@example.com',
    description='Real-time electro-hydraulic flight-control actuator emulator for ROS 2',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'eha_sim = eha_ros.cli.sim:main',
            'eha_node = eha_ros.cli.node:main',
            'eha_managed_node = eha_ros.cli.managed_node:main',
            'eha_scenario = eha_ros.cli.scenario:main',
            'eha_demo = eha_ros.cli.demo:main',
            'eha_replay = eha_ros.cli.replay:main',
            'eha_characterize = eha_ros.cli.characterize:main',
            'eha_ctl = eha_ros.cli.ctl:main',
            'eha_flight = eha_ros.cli.flight:main',
            'eha_fdm = eha_ros.cli.fdm:main',
            'eha_autopilot = eha_ros.cli.autopilot:main',
            'eha_campaign = eha_ros.cli.campaign:main',
            'eha_identify = eha_ros.cli.identify:main',
            'eha_live = eha_ros.cli.live:main',
            'eha_monitor = eha_ros.cli.monitor:main',
        ],
    },
)
