from setuptools import find_packages, setup

package_name = 'swarm_pso_apf'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Swarm search maintainers',
    maintainer_email='maintainers@swarm-search.org',
    description='Extended PSO, sensor-based APF and kinematic control (Algorithm 2).',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'controller = swarm_pso_apf.ros.controller_node:main',
        'robot = swarm_pso_apf.ros.robot_node:main',
        'localiser = swarm_pso_apf.ros.localiser_node:main',
    ]},
)
