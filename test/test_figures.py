"""figures.write_figures writes every figure as a PNG and a summary of what it measured."""

from bike_lean_ros.analysis import figures

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


def test_write_figures_writes_valid_pngs_and_a_summary_of_the_measured_numbers(tmp_path):
    measured = figures.write_figures(tmp_path, rate=100.0)

    assert [p.split('/')[-1] for p in measured['files']] == list(figures.FILES)
    for name in figures.FILES:
        if name.endswith('.png'):
            data = (tmp_path / name).read_bytes()
            assert data.startswith(PNG_MAGIC), name
            assert len(data) > 20000, f'{name}: only {len(data)} bytes'

    summary = (tmp_path / 'summary.md').read_text()
    for heading in figures.TABLE_HEADINGS:
        assert heading in summary
    for row in measured['gains']['K']:
        for value in row:
            assert figures.fmt(value) in summary
    assert figures.fmt(measured['gains']['N'][0][0]) in summary
    for mode in ('weave', 'capsize'):
        assert figures.fmt(measured['critical_speeds']['rigid'][mode], 10) in summary
        assert figures.fmt(measured['critical_speeds']['leaning'][mode]) in summary
    for value in measured['pole_zero_7mps']['rhp_zeros'] + measured['pole_zero_7mps'][
            'rhp_poles']:
        assert figures.fmt(value) in summary
    paper = measured['paper_scenario']
    for key in ('wheel_rate_error_8s', 'yaw_rate_error_lqr_8s', 'yaw_rate_error_lqr_20s',
                'yaw_rate_error_lqi_20s'):
        assert figures.fmt_error(paper[key]) in summary
    for lobe in paper['yaw_rate_lobes']:
        assert figures.fmt(lobe['peak']) in summary
    for outcome in measured['torques'].values():
        assert figures.fmt(outcome['rider_lean_torque']) in summary
    for row in measured['speed_change'].values():
        assert figures.fmt(row['rms_yaw_rate_error']) in summary
        assert figures.fmt_error(row['final_yaw_rate_error']) in summary

    # The paper's qualitative findings, as measured.
    assert [lobe['sign'] for lobe in paper['yaw_rate_lobes']] == ['+', '-', '+']
    assert paper['rider_lean_first']['sign'] == '+'
    assert paper['lean_first']['sign'] == '-'
    assert len(measured['pole_zero_7mps']['rhp_zeros']) == 2
    assert len(measured['pole_zero_7mps']['rhp_poles']) == 2
