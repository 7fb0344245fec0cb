<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="mestep" guid="{5e1f2b7c-0d1a-4c51-9f3e-7a6b2c1d0e01}"
  description="x' = u with step events wrapping x at 1 and an input event at u = 1.5 (test FMU)"
  generationTool="cosim tests" numberOfEventIndicators="1" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="mestep"/>
  <UnitDefinitions><Unit name="m"><BaseUnit m="1"/></Unit><Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="2"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous"
      description="rate of x (m/s)"><Real start="1" unit="m/s"/></ScalarVariable>
    <ScalarVariable name="x" valueReference="1" causality="local" variability="continuous" initial="exact"
      description="wrapped position in [0, 1) (m)"><Real start="0" unit="m"/></ScalarVariable>
    <ScalarVariable name="der(x)" valueReference="2" causality="local" variability="continuous"
      description="derivative of x (m/s)"><Real derivative="2" unit="m/s"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="3" causality="output" variability="continuous"
      description="unwrapped position x + n (m)"><Real unit="m"/></ScalarVariable>
    <ScalarVariable name="n" valueReference="4" causality="output" variability="discrete"
      description="wraps of x (step events) (1)"><Integer/></ScalarVariable>
    <ScalarVariable name="flips" valueReference="5" causality="output" variability="discrete"
      description="crossings of u = 1.5 (input events) (1)"><Integer/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="4" dependencies="2"/><Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/></Outputs>
    <Derivatives><Unknown index="3" dependencies="1"/></Derivatives>
    <InitialUnknowns><Unknown index="3"/><Unknown index="4"/><Unknown index="5"/><Unknown index="6"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
