from setuptools import find_packages, setup

package_name = 'swarm_fusion'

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
    description='Signal fusion and election for PSO-type swarm search (Algorithm 1).',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'fusion = swarm_fusion.ros.fusion_node:main',
    ]},
)
